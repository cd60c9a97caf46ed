//! Soak of the generated f32 tracking filter (and of its error-state twin, over an hour),
//! with the long-gap safeguard at the end: side by side with the f64 filter on a long
//! simulated log (the report's box motion ten times, 860 s, every sensor at its rate),
//! the f32 filter stays finite, accepts the same rows, keeps its quaternion covariance
//! block positive definite at every tick (the spec has no process noise on q, as in
//! MODEL.md, so that block's smallest eigenvalue settles near 1e-8 against a trace of
//! 3e-5), and its attitude stays with the f64 filter's. The bound, 0.01°, is a hundredth
//! of the filter's own attitude accuracy (about 1°): f32 changes nothing a user of the
//! attitude would see.

use estimator_runtime::sim::{box_profile, simulate, Motion, Sensors};
use generated::f32::tracking as f32_tracking;
use generated::f64::tracking as f64_tracking;

const MAX_ATTITUDE_GAP_DEG: f64 = 0.01;

/// One log sample into an f64 and an f32 filter of the modules `$m64`, `$m32`: a predict
/// at every gyro sample after the first, then the sample's vector update; both filters
/// must accept the same rows.
macro_rules! step_both {
    ($m64:ident, $m32:ident, $wide:ident, $narrow:ident, $last:ident, $sample:ident, $name:ident) => {{
        let y = $sample.v;
        let y32 = y.map(|v| v as f32);
        if $name == "gyro" {
            if let Some(t0) = $last {
                let dt = $sample.t - t0;
                $wide.predict(dt, &$m64::Inputs::default());
                $narrow.predict(dt as f32, &$m32::Inputs::default());
            }
            $last = Some($sample.t);
        }
        let (a, b): (Vec<bool>, Vec<bool>) = match $name {
            "gyro" => (ok($wide.update_gyro(y)), ok($narrow.update_gyro(y32))),
            "accel" => (ok($wide.update_accel(y)), ok($narrow.update_accel(y32))),
            "mag" => (ok($wide.update_mag(y)), ok($narrow.update_mag(y32))),
            "gps_pos" => (ok($wide.update_gps_pos(y)), ok($narrow.update_gps_pos(y32))),
            "gps_vel" => (ok($wide.update_gps_vel(y)), ok($narrow.update_gps_vel(y32))),
            other => panic!("unknown sensor {other}"),
        };
        assert_eq!(
            a, b,
            "t = {}: {} rows accepted, f64 vs f32",
            $sample.t, $name
        );
    }};
}

/// Whether the symmetric N×N `a` is positive definite (Cholesky).
fn positive_definite<const N: usize>(a: [[f64; N]; N]) -> bool {
    let mut l = [[0.0f64; N]; N];
    for i in 0..N {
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
        step_both!(
            f64_tracking,
            f32_tracking,
            wide,
            narrow,
            last_gyro,
            sample,
            name
        );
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

/// The smallest eigenvalue of a symmetric 3×3 matrix (cyclic Jacobi rotations, to
/// convergence: the off-diagonal part below 1e-30 of the matrix's square).
fn smallest_eigenvalue(mut a: [[f64; 3]; 3]) -> f64 {
    let scale: f64 = a.iter().flatten().map(|v| v * v).sum();
    for _ in 0..50 {
        let off: f64 = a[0][1].powi(2) + a[0][2].powi(2) + a[1][2].powi(2);
        if off <= 1e-30 * scale {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let (c, s) = (1.0 / (t * t + 1.0).sqrt(), t / (t * t + 1.0).sqrt());
            let mut b = a;
            for k in 0..3 {
                b[k][p] = c * a[k][p] - s * a[k][q];
                b[k][q] = s * a[k][p] + c * a[k][q];
            }
            a = b;
            for k in 0..3 {
                b[p][k] = c * a[p][k] - s * a[q][k];
                b[q][k] = s * a[p][k] + c * a[q][k];
            }
            a = b;
        }
    }
    a[0][0].min(a[1][1]).min(a[2][2])
}

/// The δθ block of an error-state filter's covariance, in f64.
fn theta_block(p: &[f64], slot: impl Fn(usize, usize) -> Option<usize>, q: usize) -> [[f64; 3]; 3] {
    let mut a = [[0.0; 3]; 3];
    for (i, row) in a.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = p[slot(q + 1 + i, q + 1 + j).expect("stored")];
        }
    }
    a
}

/// The error-state tracking filter (issue 16) over one hour of the box motion (41 boxes
/// and a rest, 3,599 s) in f32 beside f64, with no process noise on the attitude: at every
/// tick the f32 quaternion is unit within 1e-6 and its δθ covariance block positive
/// definite. Prints the smallest eigenvalue of that block over the run, f32 and f64, and
/// how far the two filters' attitudes and δθ variances drift apart; the attitude gap is
/// held to the same 0.01° as the additive filter's.
#[test]
fn the_error_state_f32_filter_stays_unit_and_positive_definite_for_an_hour() {
    use generated::f32::tracking_es as n32;
    use generated::f64::tracking_es as n64;
    let mut profile = box_profile(41);
    let total: f64 = profile.iter().map(Motion::duration).sum();
    profile.push(Motion::Rest {
        duration: 3599.0 - total,
    });
    let sim = simulate(&profile, &Sensors::default(), 3).expect("simulates");
    let log = &sim.log;
    let mut wide = n64::Filter::new();
    let mut narrow = n32::Filter::new();
    let q = n64::idx::Q;
    let mut last_gyro: Option<f64> = None;
    let (mut ticks, mut worst_gap, mut worst_unit) = (0usize, 0.0f64, 0.0f64);
    let (mut min32, mut min64, mut worst_var) = (f64::INFINITY, f64::INFINITY, 0.0f64);
    for sample in &log.samples {
        let name = log.sensors[sample.sensor].as_str();
        step_both!(n64, n32, wide, narrow, last_gyro, sample, name);
        if name != "gyro" {
            continue;
        }
        ticks += 1;
        let q32: Vec<f64> = narrow.state.x[q..q + 4]
            .iter()
            .map(|&v| f64::from(v))
            .collect();
        let unit = (q32.iter().map(|v| v * v).sum::<f64>().sqrt() - 1.0).abs();
        worst_unit = worst_unit.max(unit);
        assert!(unit <= 1e-6, "t = {}: |q| − 1 = {unit:e}", sample.t);
        let p32: Vec<f64> = narrow.cov.p.iter().map(|&v| f64::from(v)).collect();
        let b32 = theta_block(&p32, n32::Covariance::slot, q);
        let b64 = theta_block(&wide.cov.p, n64::Covariance::slot, q);
        assert!(
            positive_definite(b32),
            "t = {}: f32 δθ block not positive definite: {b32:?}",
            sample.t
        );
        min32 = min32.min(smallest_eigenvalue(b32));
        min64 = min64.min(smallest_eigenvalue(b64));
        for i in 0..3 {
            worst_var = worst_var.max((b32[i][i] / b64[i][i] - 1.0).abs());
        }
        worst_gap = worst_gap.max(attitude_gap_deg(&wide.state.x[q..q + 4], &q32));
    }
    assert!(ticks > 89_000, "{ticks} IMU ticks");
    eprintln!(
        "error-state f32 over {ticks} ticks: attitude at most {worst_gap:.2e}° from f64's, \
         | |q| − 1 | at most {worst_unit:.1e}, smallest eigenvalue of the δθ block {min32:.3e} \
         (f64: {min64:.3e}), δθ variances within {worst_var:.1e} relative of f64's"
    );
    assert!(
        worst_gap < MAX_ATTITUDE_GAP_DEG,
        "f32 attitude {worst_gap:.2e}° from f64's"
    );
}

#[test]
fn the_smallest_eigenvalue_is_found() {
    // diag(3, 1, 2) rotated by a rotation about z: same eigenvalues.
    let (c, s) = (0.6f64, 0.8f64);
    let a = [
        [3.0 * c * c + s * s, (3.0 - 1.0) * c * s, 0.0],
        [(3.0 - 1.0) * c * s, 3.0 * s * s + c * c, 0.0],
        [0.0, 0.0, 2.0],
    ];
    assert!((smallest_eigenvalue(a) - 1.0).abs() < 1e-12);
    assert!(
        (smallest_eigenvalue([[1.0, 0.0, 0.0], [0.0, 1e-9, 0.0], [0.0, 0.0, 5.0]]) - 1e-9).abs()
            < 1e-20
    );
}

/// The covariance of a filter over its stored indices (`q_0` of an error-state quaternion
/// has none), as a dense matrix.
fn stored_covariance(f: &dyn estimator_core::Filter<Scalar = f64>) -> nalgebra::DMatrix<f64> {
    let n = f.state().len();
    let idx: Vec<usize> = (0..n)
        .filter(|&i| f.covariance_slot(i, i).is_some())
        .collect();
    nalgebra::DMatrix::from_fn(idx.len(), idx.len(), |a, b| {
        f.covariance_entry(idx[a], idx[b])
    })
}

/// A 1,000 s gap with no measurement at all, predicted in 40 ms steps through
/// [`estimator_core::safeguard::PredictionLimit`] (limit 10 s), on the error-state
/// tracking filter: with the limit, every 10 s the states whose variance outgrew the
/// initial one are reset to it, so P stays positive definite and below the initial
/// variances for the whole gap, and after it the filter re-converges (attitude within
/// 2°, twice the filter's own σ of about 1°, 60 s after the gap). Without the limit the
/// same gap ends with variances of order 1e13 (`r`: the acceleration's random walk of
/// density 1 integrated twice, `t⁵/20` = 5e13 for 1,000 s; measured at the gap's last
/// prediction), far above the largest initial one (100): the bound 1e5 says the gap did
/// grow P, which the limit then kept at its initial scale.
#[test]
fn a_long_gap_resets_the_uncertain_states_and_the_filter_reconverges() {
    use estimator_core::safeguard::PredictionLimit;
    use estimator_core::Filter;
    use generated::f64::tracking_es as es;
    let gap = (60.0, 1060.0);
    let sim =
        simulate(&[Motion::Rest { duration: 1120.0 }], &Sensors::default(), 5).expect("simulates");
    let initial: Vec<f64> = {
        let f = es::Filter::new();
        (0..f.state.x.len())
            .map(|i| Filter::covariance_entry(&f, i, i))
            .collect()
    };
    let mut f = es::Filter::new();
    let mut unlimited = es::Filter::new();
    let mut limit = PredictionLimit::new(10.0);
    let (mut last, mut resets) = (None::<f64>, 0usize);
    let mut worst_unlimited = 0.0f64;
    for sample in &sim.log.samples {
        let name = sim.log.sensors[sample.sensor].as_str();
        if name == "gyro" {
            if let Some(t0) = last {
                let dt = sample.t - t0;
                f.predict(dt, &es::Inputs::default());
                unlimited.predict(dt, &es::Inputs::default());
                if sample.t > gap.0 && sample.t < gap.1 {
                    worst_unlimited = (0..initial.len())
                        .map(|i| Filter::covariance_entry(&unlimited, i, i))
                        .fold(worst_unlimited, f64::max);
                }
                resets += limit.predicted(&mut f, dt, &initial);
                let p = stored_covariance(&f);
                assert!(
                    p.clone().cholesky().is_some(),
                    "t = {}: P indefinite",
                    sample.t
                );
            }
            last = Some(sample.t);
        }
        if sample.t > gap.0 && sample.t < gap.1 {
            continue;
        }
        let m = Filter::measurement_index(&f, name).expect("measurement");
        let mut out = [Ok(estimator_core::Innovation { nu: 0.0, s: 0.0 }); 3];
        Filter::update_measurement(&mut f, m, &sample.v, &[], &mut out);
        let mut ignored = out;
        Filter::update_measurement(&mut unlimited, m, &sample.v, &[], &mut ignored);
        limit.fused(out.iter().any(Result::is_ok));
    }
    eprintln!("{resets} states reset during the gap; without the limit the largest variance is {worst_unlimited:.1e}");
    assert!(resets > 0, "no reset during a 1,000 s gap");
    assert!(
        worst_unlimited > 1e5,
        "the unlimited filter's P: {worst_unlimited:e}"
    );
    let rc = sim
        .truth
        .columns
        .iter()
        .position(|c| c == "r_0")
        .expect("r_0");
    let pos_err = (0..3)
        .map(|i| (f.state.x[i] - sim.truth.rows.last().expect("truth")[rc + i]).powi(2))
        .sum::<f64>()
        .sqrt();
    // The position drifted by kilometres during the gap (a constant acceleration estimate
    // integrated twice): the GPS rows stay gated after it, and it is the run loop's
    // lock-out (`runtime/src/lockout.rs`) that reopens them; the attitude re-converges
    // from the IMU and magnetometer alone.
    eprintln!("position error 60 s after the gap (GPS gated): {pos_err:.0} m");
    let truth = sim.truth.rows.last().expect("truth");
    let qc = sim
        .truth
        .columns
        .iter()
        .position(|c| c == "q_0")
        .expect("q_0");
    let q = es::idx::Q;
    let gap_deg = attitude_gap_deg(&f.state.x[q..q + 4], &truth[qc..qc + 4]);
    eprintln!("attitude error 60 s after the gap: {gap_deg:.3}°");
    assert!(
        gap_deg < 2.0,
        "attitude error {gap_deg}° after re-convergence"
    );
}
