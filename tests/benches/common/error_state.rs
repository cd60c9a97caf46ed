//! Additive `tracking` against its error-state twin `tracking_es` (issue 16), compiled
//! modules in f64 and f32, in the same run:
//!
//! - `imu_step/<filter>`: one 40 ms IMU step, `predict(Te)` then the gyro and
//!   accelerometer vector updates (three rows each);
//! - `mag_step/<filter>`: the magnetometer vector update that follows it.
//!
//! The calls and their order are the firmware replay's (`firmware-target/src/replay.rs`),
//! on the firmware's sensor log (`firmware-target/src/log.rs`, included here): every filter
//! is first run through the log's first [`WARMUP_TICKS`] ticks, so all four start from the
//! state their own filter reaches on the same data, and the benchmarked step is the next
//! tick's (one with a magnetometer sample). Each iteration starts from a fresh copy of the
//! filter (`iter_batched_ref`, copy not timed).

use std::hint::black_box;

use criterion::{BatchSize, Criterion};

#[path = "../../../firmware-target/src/log.rs"]
#[allow(dead_code)]
mod log;

/// Ticks replayed before the benchmarked step (8 s of the log's turns).
const WARMUP_TICKS: usize = 200;

/// The first tick from [`WARMUP_TICKS`] on with a magnetometer sample.
fn bench_tick() -> usize {
    (WARMUP_TICKS..log::TICKS)
        .find(|&k| log::LOG[k].mag_due)
        .expect("the log has magnetometer samples after the warm-up")
}

/// Benchmarks one generated module (`$m`, scalar `$s`) as `<group>/$name`.
macro_rules! bench_filter {
    ($c:expr, $name:literal, $m:path, $s:ty) => {{
        use $m as m;
        let widen = |v: [f32; 3]| v.map(|a| a as $s);
        let dt = log::TE as $s;
        let tick = bench_tick();
        let mut f = m::Filter::new();
        for s in &log::LOG[..tick] {
            f.predict(dt, &m::Inputs::default());
            let _ = f.update_gyro(widen(s.gyro));
            let _ = f.update_accel(widen(s.accel));
            if s.mag_due {
                let _ = f.update_mag(widen(s.mag));
            }
            if s.gps_due {
                let _ = f.update_gps_pos(widen(s.gps_pos));
                let _ = f.update_gps_vel(widen(s.gps_vel));
            }
        }
        let s = &log::LOG[tick];
        let (gyro, accel, mag) = (widen(s.gyro), widen(s.accel), widen(s.mag));
        let imu = |f: &mut m::Filter| {
            f.predict(black_box(dt), black_box(&m::Inputs::default()));
            let g = f.update_gyro(black_box(gyro));
            let a = f.update_accel(black_box(accel));
            (g, a)
        };
        let start = f;
        let (g, a) = imu(&mut f);
        let after_imu = f;
        let accepted = |r: &[Result<m::Innovation, m::Reject>]| r.iter().all(|r| r.is_ok());
        assert!(
            accepted(&g) && accepted(&a) && accepted(&f.update_mag(mag)),
            "{}: the benchmarked rows are accepted",
            $name
        );
        $c.benchmark_group("imu_step").bench_function($name, |b| {
            b.iter_batched_ref(|| start, |f| imu(f), BatchSize::SmallInput)
        });
        $c.benchmark_group("mag_step").bench_function($name, |b| {
            b.iter_batched_ref(
                || after_imu,
                |f| f.update_mag(black_box(mag)),
                BatchSize::SmallInput,
            )
        });
    }};
}

/// The four filters' `imu_step` and `mag_step`.
pub fn benches(c: &mut Criterion) {
    bench_filter!(c, "tracking_f64", generated::f64::tracking, f64);
    bench_filter!(c, "tracking_es_f64", generated::f64::tracking_es, f64);
    bench_filter!(c, "tracking_f32", generated::f32::tracking, f32);
    bench_filter!(c, "tracking_es_f32", generated::f32::tracking_es, f32);
}
