//! Soak of the generated f32 tracking filter: side by side with the f64 filter on a long
//! simulated log (the report's box motion ten times, 860 s, every sensor at its rate),
//! the f32 filter stays finite, accepts the same rows, keeps its quaternion covariance
//! block positive definite at every tick (the spec has no process noise on q, as in
//! MODEL.md, so that block's smallest eigenvalue settles near 1e-8 against a trace of
//! 3e-5), and its attitude stays with the f64 filter's. The bound, 0.01°, is a hundredth
//! of the filter's own attitude accuracy (about 1°): f32 changes nothing a user of the
//! attitude would see.

use estimator_runtime::sim::{box_profile, simulate, Sensors};
use generated::f32::tracking as f32_tracking;
use generated::f64::tracking as f64_tracking;

const MAX_ATTITUDE_GAP_DEG: f64 = 0.01;

/// Whether the symmetric 4×4 `a` is positive definite (Cholesky).
fn positive_definite(a: [[f64; 4]; 4]) -> bool {
    let mut l = [[0.0f64; 4]; 4];
    for i in 0..4 {
        for j in 0..=i {
            let s: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
            if i == j {
                let d = a[i][i] - s;
                // Not positive, or NaN.
                if d.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
                    return false;
                }
                l[i][i] = d.sqrt();
            } else {
                l[i][j] = (a[i][j] - s) / l[j][j];
            }
        }
    }
    true
}

/// P_qq of the f32 filter, in f64.
fn quaternion_block(f: &f32_tracking::Filter) -> [[f64; 4]; 4] {
    let q = f32_tracking::idx::Q;
    let mut a = [[0.0; 4]; 4];
    for (i, row) in a.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            let slot = f32_tracking::Covariance::slot(q + i, q + j).expect("stored");
            *v = f64::from(f.cov.p[slot]);
        }
    }
    a
}

/// The angle between two attitudes [°].
fn attitude_gap_deg(a: &[f64], b: &[f64]) -> f64 {
    let dot: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>().abs();
    let norms =
        a.iter().map(|x| x * x).sum::<f64>().sqrt() * b.iter().map(|x| x * x).sum::<f64>().sqrt();
    2.0 * (dot / norms).min(1.0).acos().to_degrees()
}

#[test]
fn the_f32_filter_stays_with_the_f64_filter_over_860_s() {
    let sim = simulate(&box_profile(10), &Sensors::default(), 3).expect("simulates");
    let log = &sim.log;
    let mut wide = f64_tracking::Filter::new();
    let mut narrow = f32_tracking::Filter::new();
    let q = f64_tracking::idx::Q;
    let mut last_gyro: Option<f64> = None;
    let (mut ticks, mut worst_gap) = (0usize, 0.0f64);
    for sample in &log.samples {
        let name = log.sensors[sample.sensor].as_str();
        let y = sample.v;
        let y32 = y.map(|v| v as f32);
        if name == "gyro" {
            if let Some(t0) = last_gyro {
                let dt = sample.t - t0;
                wide.predict(dt, &f64_tracking::Inputs::default());
                narrow.predict(dt as f32, &f32_tracking::Inputs::default());
            }
            last_gyro = Some(sample.t);
        }
        let (a, b): (Vec<bool>, Vec<bool>) = match name {
            "gyro" => (ok(wide.update_gyro(y)), ok(narrow.update_gyro(y32))),
            "accel" => (ok(wide.update_accel(y)), ok(narrow.update_accel(y32))),
            "mag" => (ok(wide.update_mag(y)), ok(narrow.update_mag(y32))),
            "gps_pos" => (ok(wide.update_gps_pos(y)), ok(narrow.update_gps_pos(y32))),
            "gps_vel" => (ok(wide.update_gps_vel(y)), ok(narrow.update_gps_vel(y32))),
            other => panic!("unknown sensor {other}"),
        };
        assert_eq!(a, b, "t = {}: {name} rows accepted, f64 vs f32", sample.t);
        if name == "gyro" {
            ticks += 1;
            assert!(
                narrow.state.x.iter().all(|v| v.is_finite())
                    && narrow.cov.p.iter().all(|v| v.is_finite()),
                "t = {}: f32 filter not finite",
                sample.t
            );
            assert!(
                positive_definite(quaternion_block(&narrow)),
                "t = {}: f32 P_qq not positive definite: {:?}",
                sample.t,
                quaternion_block(&narrow)
            );
            let q32: Vec<f64> = narrow.state.x[q..q + 4]
                .iter()
                .map(|&v| f64::from(v))
                .collect();
            let gap = attitude_gap_deg(&wide.state.x[q..q + 4], &q32);
            worst_gap = worst_gap.max(gap);
        }
    }
    assert!(ticks > 21_000, "{ticks} IMU ticks");
    eprintln!("f32 attitude at most {worst_gap:.2e}° from f64's over {ticks} ticks");
    assert!(
        worst_gap < MAX_ATTITUDE_GAP_DEG,
        "f32 attitude {worst_gap:.2e}° from f64's"
    );
}

fn ok<E>(results: [Result<impl Sized, E>; 3]) -> Vec<bool> {
    results.iter().map(Result::is_ok).collect()
}

#[test]
fn the_positive_definiteness_check_tells_them_apart() {
    let id = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ];
    let mut indefinite = id;
    indefinite[2][3] = 1.5; // eigenvalues 1 ± 1.5 in that 2×2 block
    indefinite[3][2] = 1.5;
    let mut singular = id;
    singular[1][1] = 0.0;
    let mut nan = id;
    nan[0][0] = f64::NAN;
    for (what, m, want) in [
        ("identity", id, true),
        ("indefinite", indefinite, false),
        ("singular", singular, false),
        ("NaN", nan, false),
    ] {
        assert_eq!(positive_definite(m), want, "{what}");
    }
}
