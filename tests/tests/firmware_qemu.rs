//! The generated f32 tracking filter in Cortex-M4F firmware, run under QEMU, against the
//! same generated code on the host and against the f64 dense reference EKF.
//!
//! The firmware (`firmware-target/`, speed-first build) replays the 20 s sensor log of
//! `firmware-target/src/log.rs` and prints its final state and covariance diagonal as
//! IEEE-754 bits. This test includes the same `log.rs` and `replay.rs` with `#[path]`, so
//! the host runs the very same calls in the same order on the same samples.
//!
//! The same firmware with the generated C filter instead (feature `c-filter`,
//! arm-none-eabi-gcc at `-O2` and `-Os`) must end in the bits of the Rust firmware of the
//! same configuration (speed-first, size-first).
//!
//! Needs `qemu-system-arm` (and `arm-none-eabi-gcc` for the C builds) and the
//! `thumbv7em-none-eabihf` target: skipped with a message when missing on a developer
//! machine, failed when `CI` is set.

mod firmware;

#[path = "../../firmware-target/src/log.rs"]
#[allow(dead_code)]
mod log;
#[path = "../../firmware-target/src/replay.rs"]
#[allow(dead_code)]
mod replay;

use std::sync::OnceLock;

use estimator_tests::{specs, ReferenceEkf, UpdateForm};
use firmware::qemu::Output;
use generated::f32::tracking::{Covariance, Filter, N_STATES};

/// The firmware's report, built and run once for all tests of this file (`None`: skipped).
fn firmware_output() -> Option<&'static Output> {
    static OUT: OnceLock<Option<Output>> = OnceLock::new();
    OUT.get_or_init(|| {
        let qemu = firmware::require_tool("qemu-system-arm")?;
        let elf = firmware::build(firmware::Config::Speed);
        Some(Output::parse(&firmware::qemu::run(&qemu, &elf)))
    })
    .as_ref()
}

/// The firmware in the other configurations: the C filter (feature `c-filter`) at `-O2`
/// and at `-Os`, and the Rust size-first build the latter is compared with (`None`:
/// skipped, QEMU or arm-none-eabi-gcc missing on a developer machine).
fn other_firmware_outputs() -> Option<&'static [(firmware::Config, Output)]> {
    static OUT: OnceLock<Option<Vec<(firmware::Config, Output)>>> = OnceLock::new();
    OUT.get_or_init(|| {
        let qemu = firmware::require_tool("qemu-system-arm")?;
        firmware::require_tool("arm-none-eabi-gcc")?;
        let configs = [
            firmware::Config::CSpeed,
            firmware::Config::Size,
            firmware::Config::CSize,
        ];
        Some(
            configs
                .into_iter()
                .map(|c| {
                    (
                        c,
                        Output::parse(&firmware::qemu::run(&qemu, &firmware::build(c))),
                    )
                })
                .collect(),
        )
    })
    .as_deref()
}

/// The host run of the same generated f32 code on the same log.
fn host_run() -> (Filter, replay::Report) {
    let mut filter = Filter::new();
    let report = replay::replay(&mut filter, &log::LOG, &mut replay::NoClock);
    (filter, report)
}

fn diagonal(f: &Filter) -> Vec<f32> {
    (0..N_STATES)
        .map(|i| {
            Covariance::slot(i, i)
                .and_then(|k| f.cov.p.get(k))
                .copied()
                .unwrap_or(f32::NAN)
        })
        .collect()
}

/// Distance in units in the last place: the number of f32 values between `a` and `b`.
fn ulps(a: f32, b: f32) -> u64 {
    assert!(!a.is_nan() && !b.is_nan(), "NaN: {a} vs {b}");
    let ordered = |x: f32| {
        let b = x.to_bits();
        if b & 0x8000_0000 != 0 {
            -i64::from(b & 0x7fff_ffff)
        } else {
            i64::from(b)
        }
    };
    ordered(a).abs_diff(ordered(b))
}

/// Largest difference allowed between the firmware and the host, per value.
///
/// Both run the same instruction sequence of IEEE-754 binary32 operations: rustc never
/// contracts `a * b + c` into a fused multiply-add (on either target) and the Cortex-M4F
/// FPU runs with its reset FPSCR (round to nearest, no flush-to-zero, no default NaN);
/// `+ − × ÷` and `sqrt` are correctly rounded on both (libm's `sqrtf`: software on the
/// M4F, SSE on x86-64). So the results are expected bit-identical. A few ULP of slack
/// covers a libm function that is not correctly rounded and has an architecture-specific
/// version (none is used by this spec today); anything more is a real divergence.
const MAX_ULPS: u64 = 4;

#[test]
fn firmware_output_is_the_host_output_within_a_few_ulps() {
    let Some(fw) = firmware_output() else { return };
    let (host, report) = host_run();
    assert_eq!(fw.steps, u64::from(report.steps));
    assert_eq!(fw.mag_steps, u64::from(report.mag_steps));
    assert_eq!(fw.gps_steps, u64::from(report.gps_steps));
    assert_eq!(fw.accepted, u64::from(report.accepted));
    assert_eq!(fw.rejected, report.rejected.map(u64::from));
    let mut worst = 0;
    for (what, fw_v, host_v) in [
        ("x", &fw.x, host.state.x.to_vec()),
        ("P diagonal", &fw.pdiag, diagonal(&host)),
    ] {
        assert_eq!(fw_v.len(), N_STATES, "{what} length");
        for (i, (&a, &b)) in fw_v.iter().zip(host_v.iter()).enumerate() {
            let d = ulps(a, b);
            assert!(
                d <= MAX_ULPS,
                "{what}[{i}]: firmware {a:e} vs host {b:e} ({d} ULP)"
            );
            worst = worst.max(d);
        }
    }
    eprintln!("firmware vs host: largest difference {worst} ULP over 38 values");
}

#[test]
fn firmware_replays_the_whole_log_with_every_row_accepted() {
    let Some(fw) = firmware_output() else { return };
    assert_eq!(fw.steps, log::TICKS as u64);
    // 20 s at one sample per 140 ± 5 ms: between 20/0.145 and 20/0.135 samples.
    assert!(
        (137..=149).contains(&fw.mag_steps),
        "mag steps {}",
        fw.mag_steps
    );
    assert_eq!(fw.gps_steps, (log::TICKS / log::GPS_EVERY) as u64);
    assert_eq!(
        fw.accepted,
        6 * fw.steps + 3 * fw.mag_steps + 6 * fw.gps_steps
    );
    assert_eq!(
        fw.rejected, [0; 5],
        "no gate is set and the log is finite and plausible"
    );
    assert_eq!(fw.filter_bytes, std::mem::size_of::<Filter>() as u64);
}

/// `f32 − f64` of the final state, as a fraction of the reference's standard deviation.
const STATE_SIGMAS: f64 = 0.01;
/// Relative difference of the final variances.
const VARIANCE_REL: f64 = 0.01;

/// Firmware (f32) against the dense reference EKF (f64, Plain covariance form like the
/// generated code, same log, same order, same rejection rules).
///
/// Tolerances: each state may differ by 1% of the reference's own posterior standard
/// deviation, and each variance by 1%. Rounding in f32 (unit roundoff 6e-8) perturbs
/// every update slightly; a stable filter does not accumulate such perturbations but
/// forgets them at the rate it forgets its initial condition, so the end-of-run difference
/// should stay orders of magnitude below what the filter itself claims as its uncertainty
/// — 1% of σ is far below anything a user of the estimate could notice, and a wrong
/// Jacobian entry or a mis-ordered update shows up as a difference of order σ.
#[test]
fn firmware_output_is_close_to_the_f64_reference() {
    let Some(fw) = firmware_output() else { return };
    let model = specs::tracking().unwrap_or_else(|d| panic!("tracking.est:\n{d}"));
    let mut ekf = ReferenceEkf::new(model);
    ekf.form = UpdateForm::Plain;
    let index = |name: &str| {
        ekf.measurement_index(name)
            .unwrap_or_else(|| panic!("no measurement {name}"))
    };
    let (gyro, accel, mag) = (index("gyro"), index("accel"), index("mag"));
    let (gps_pos, gps_vel) = (index("gps_pos"), index("gps_vel"));
    for s in &log::LOG {
        ekf.predict(f64::from(log::TE), &[])
            .expect("predict evaluates");
        for (meas, ys) in [(gyro, s.gyro), (accel, s.accel)] {
            for (row, y) in ys.iter().enumerate() {
                ekf.fuse(meas, row, f64::from(*y)).expect("accepted");
            }
        }
        if s.mag_due {
            for (row, y) in s.mag.iter().enumerate() {
                ekf.fuse(mag, row, f64::from(*y)).expect("accepted");
            }
        }
        if s.gps_due {
            for (meas, ys) in [(gps_pos, s.gps_pos), (gps_vel, s.gps_vel)] {
                for (row, y) in ys.iter().enumerate() {
                    ekf.fuse(meas, row, f64::from(*y)).expect("accepted");
                }
            }
        }
    }
    let mut worst_sigmas: f64 = 0.0;
    let mut worst_rel: f64 = 0.0;
    for i in 0..N_STATES {
        let sigma = ekf.p[(i, i)].sqrt();
        let dx = (f64::from(fw.x[i]) - ekf.x[i]).abs();
        assert!(
            dx <= STATE_SIGMAS * sigma,
            "x[{i}]: firmware {} vs reference {} (σ {sigma:e})",
            fw.x[i],
            ekf.x[i]
        );
        let rel = (f64::from(fw.pdiag[i]) - ekf.p[(i, i)]).abs() / ekf.p[(i, i)];
        assert!(
            rel <= VARIANCE_REL,
            "P[{i},{i}]: firmware {} vs reference {} ({rel:e} relative)",
            fw.pdiag[i],
            ekf.p[(i, i)]
        );
        worst_sigmas = worst_sigmas.max(dx / sigma);
        worst_rel = worst_rel.max(rel);
    }
    eprintln!(
        "firmware vs f64 reference: largest state difference {worst_sigmas:.2e} σ, \
         largest variance difference {worst_rel:.2e} relative"
    );
}

/// A sanity check of the log (not of the filter's accuracy): by the end, at rest after
/// eight turns, the estimate is within a few degrees of the true attitude and near the
/// true gyro bias. The turns are hard for a 25 Hz Euler-discretised model (up to 0.24 rad
/// per step), so the bounds are loose; a wrong sign or axis in the log gives tens of
/// degrees.
#[test]
fn the_replayed_filter_tracks_the_true_attitude_and_gyro_bias() {
    let (host, _) = host_run();
    let q = &host.state.x[9..13];
    let truth = log::LOG[log::TICKS - 1].q_true;
    let dot: f32 = q.iter().zip(truth.iter()).map(|(a, b)| a * b).sum();
    let angle_deg = 2.0 * dot.abs().min(1.0).acos().to_degrees();
    let bias = &host.state.x[16..19];
    let bias_err = bias
        .iter()
        .zip(log::GYRO_BIAS.iter())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    eprintln!("final attitude error {angle_deg:.3}°, gyro bias error {bias_err:e} rad/s");
    assert!(angle_deg < 5.0, "attitude error {angle_deg}°");
    assert!(bias_err < 0.01, "gyro bias error {bias_err} rad/s");
}

/// The log's own consistency: unit true quaternions, the accelerometer seeing gravity
/// (|a| ≈ g0) and the magnetometer the unit field, within the noise.
#[test]
fn the_log_is_consistent_with_the_sensor_models() {
    let norm = |v: &[f32]| v.iter().map(|a| a * a).sum::<f32>().sqrt();
    for (k, s) in log::LOG.iter().enumerate() {
        assert!(
            (norm(&s.q_true) - 1.0).abs() < 1e-5,
            "tick {k}: |q| {}",
            norm(&s.q_true)
        );
        // Noise σ per axis: 0.1 m/s² and 0.032; 6σ·√3 bounds the norm error.
        assert!(
            (norm(&s.accel) - log::G0).abs() < 1.1,
            "tick {k}: |a| {}",
            norm(&s.accel)
        );
        assert!(
            (norm(&s.mag) - 1.0).abs() < 0.33,
            "tick {k}: |m| {}",
            norm(&s.mag)
        );
    }
    let (s, c) = log::sin_cos(1.0);
    assert!((s - 1f32.sin()).abs() < 1e-6 && (c - 1f32.cos()).abs() < 1e-6);
    let (s, c) = log::sin_cos(3.0);
    assert!((s - 3f32.sin()).abs() < 1e-6 && (c - 3f32.cos()).abs() < 1e-6);
}

/// The generated C filter, compiled by arm-none-eabi-gcc into the same firmware, ends in
/// the Rust firmware's bits: at `-O2` (fused vector updates) those of the speed-first
/// build, at `-Os` (looped correction, the vector updates calling the rows) those of the
/// size-first build — 0 ULP on the 19 states and the 19 variances, the same rows accepted
/// and rejected, the same struct size on both sides of the FFI. (The two builds differ
/// from each other: fused rows round differently from rows in turn.)
#[test]
fn c_firmware_output_is_the_rust_firmware_output_bit_for_bit() {
    let (Some(speed), Some(others)) = (firmware_output(), other_firmware_outputs()) else {
        return;
    };
    let output = |config| {
        others
            .iter()
            .find(|(c, _)| *c == config)
            .map(|(_, o)| o)
            .expect("built")
    };
    let pairs = [
        (firmware::Config::CSpeed, speed, "-O2"),
        (
            firmware::Config::CSize,
            output(firmware::Config::Size),
            "-Os",
        ),
    ];
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for (config, rust, expected_opt) in pairs {
        let c = output(config);
        let what = config.key();
        let (opt, size) = c
            .c_filter
            .clone()
            .expect("the C build reports its C filter");
        assert_eq!(opt, expected_opt, "{what}");
        assert_eq!(
            size, c.filter_bytes,
            "{what}: sizeof(tracking_filter) vs the Rust mirror"
        );
        assert_eq!(c.filter_bytes, rust.filter_bytes, "{what}: filter RAM");
        assert_eq!(c.accepted, rust.accepted, "{what}");
        assert_eq!(c.rejected, rust.rejected, "{what}");
        assert_eq!(bits(&c.x), bits(&rust.x), "{what}: state");
        assert_eq!(bits(&c.pdiag), bits(&rust.pdiag), "{what}: P diagonal");
        eprintln!("{what} ({opt}): 38 values bit-identical to the Rust firmware");
    }
}
