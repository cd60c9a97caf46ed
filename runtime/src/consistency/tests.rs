//! The NEES and NIS on cases with known answers.

use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

use super::error::{mahalanobis, ErrorMap, Part};
use super::*;
use crate::experiments::{demo, run_builtin_checked};
use crate::sim::parse_profile;

/// The orientation filter's layout: a quaternion at 0..4, then six plain elements, the
/// truth in the same order.
fn layout() -> ErrorMap {
    let mut parts = vec![Part::Attitude {
        offset: 0,
        truth: [0, 1, 2, 3],
        error_state: false,
    }];
    parts.extend((4..10).map(|i| Part::Plain { state: i, truth: i }));
    ErrorMap { parts }
}

fn rot_x(angle: f64) -> [f64; 4] {
    [(angle / 2.0).cos(), (angle / 2.0).sin(), 0.0, 0.0]
}

/// Truth quaternion, estimate, plain errors, the NEES by hand.
type Case = ([f64; 4], [f64; 4], [f64; 6], f64);

/// Hand-checked: with `P = σ² I` the attitude block maps to `4σ² I` (`J Jᵀ = 4 I`), and an
/// error of angle `a` about x has `δθ = (2 sin(a/2), 0, 0)`: NEES `sin²(a/2)/σ²` plus the
/// plain elements' `Σ e²/σ²`. The estimate's sign does not matter; a truth turned by 90°
/// in yaw with the same body error gives the same NEES.
#[test]
fn the_nees_of_hand_checked_errors() {
    let s2 = 1e-4;
    let yaw90 = [0.5f64.sqrt(), 0.0, 0.0, 0.5f64.sqrt()];
    let cases: [Case; 4] = [
        (
            [1.0, 0.0, 0.0, 0.0],
            rot_x(0.02),
            [0.0; 6],
            (0.01f64).sin().powi(2) / s2,
        ),
        (
            [1.0, 0.0, 0.0, 0.0],
            rot_x(0.02).map(|v| -v),
            [0.0; 6],
            (0.01f64).sin().powi(2) / s2,
        ),
        (
            yaw90,
            crate::math::quat_mul(yaw90, rot_x(0.02)),
            [0.0; 6],
            (0.01f64).sin().powi(2) / s2,
        ),
        (
            [1.0, 0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0, 0.0],
            [0.01, 0.0, -0.02, 0.0, 0.0, 0.03],
            14.0,
        ),
    ];
    let map = layout();
    assert_eq!(map.dof(), 9);
    for (qt, qe, plain, want) in cases {
        let x: Vec<f64> = qe.iter().chain(&plain).copied().collect();
        let truth: Vec<f64> = qt.iter().chain(&[0.0; 6]).copied().collect();
        let p = |i: usize, j: usize| if i == j { s2 } else { 0.0 };
        let (e, c) = map.error(&x, &p, &|k| truth[k]);
        let got = mahalanobis(&e, c);
        assert!(
            (got - want).abs() < 1e-9 * want,
            "{qt:?} {qe:?}: {got} against {want}"
        );
    }
}

/// A linear-Gaussian case where the expected NEES is `n`: estimates `x̂ = x + L z` drawn
/// with a full covariance `P = L Lᵀ` (the quaternion's four components correlated with
/// the rest) around a turned truth. `δθ = J x̂_q = J L_q z` exactly (`J q = 0`), so each
/// NEES is `χ²(9)` and the mean of 4000 is within `χ²(36000)/4000` = [8.87, 9.13] (with
/// this seed: 8.985). 5 % of the draws fall outside the single-draw band, ± 0.34 % (the
/// binomial deviation of 4000 draws): the bound [4 %, 6 %] is ± 3 of those (measured:
/// 4.25 %).
#[test]
fn the_nees_of_errors_drawn_from_the_covariance_averages_its_dof() {
    let mut rng = StdRng::seed_from_u64(7);
    let n = 10;
    let l = DMatrix::from_fn(n, n, |i, j| match i.cmp(&j) {
        std::cmp::Ordering::Less => 0.0,
        std::cmp::Ordering::Equal => 0.01 * (1.0 + i as f64),
        std::cmp::Ordering::Greater => 0.004 * rng.sample::<f64, _>(StandardNormal),
    });
    let p = &l * l.transpose();
    let qt = crate::math::normalize4([0.9, 0.1, -0.3, 0.2]);
    let truth: Vec<f64> = qt
        .iter()
        .chain(&[0.5, -0.2, 0.1, 0.01, 0.02, -0.01])
        .copied()
        .collect();
    let map = layout();
    let draws = 4000;
    let (mut sum, mut outside) = (0.0, 0);
    let band = chi2::band(9.0).expect("band");
    for _ in 0..draws {
        let z = DVector::from_fn(n, |_, _| rng.sample::<f64, _>(StandardNormal));
        let x = DVector::from_vec(truth.clone()) + &l * z;
        let (e, c) = map.error(x.as_slice(), &|i, j| p[(i, j)], &|k| truth[k]);
        let v = mahalanobis(&e, c);
        sum += v;
        outside += usize::from(!(band.0..=band.1).contains(&v));
    }
    let mean = sum / draws as f64;
    let (lo, hi) = chi2::mean_band(draws, 9.0).expect("band");
    assert!(
        mean > lo && mean < hi,
        "mean NEES {mean}, band [{lo}, {hi}]"
    );
    let frac = outside as f64 / draws as f64;
    assert!(
        (0.04..0.06).contains(&frac),
        "{frac} outside the single-draw band"
    );
}

/// The recorder's NIS per sensor is the run statistics' mean NIS (`Σ ν²/s` over the
/// accepted rows), computed on another path; its NEES covers the tracking filter's 19
/// states less the quaternion's norm: 18 degrees of freedom.
#[test]
fn the_recorder_agrees_with_the_run_statistics() {
    let mut s = demo(1);
    s.profile = parse_profile("rest:2+box:1", 1).expect("profile");
    let (o, c) = run_builtin_checked(&s).expect("runs");
    assert_eq!(c.dof, 18);
    assert_eq!(c.t, o.result.estimates.t);
    let sum = c.summary(f64::NEG_INFINITY);
    for (name, stat) in &sum.nis {
        let rows: Vec<_> = o
            .result
            .rows
            .iter()
            .filter(|r| r.name.starts_with(&format!("{name}_")))
            .collect();
        let accepted: u64 = rows.iter().map(|r| r.accepted).sum();
        let nis: f64 = rows.iter().map(|r| r.nis_sum).sum();
        assert_eq!(stat.count as u64, accepted, "{name}");
        assert!((stat.mean - nis / accepted as f64).abs() < 1e-12, "{name}");
    }
    assert_eq!(sum.nis.len(), 5);
    assert!(sum.nees.is_some() && sum.attitude.is_some());
}

/// Hand-checked for an error-state quaternion: P's δθ block (indices 1..4, `q_0`'s row
/// zero) is the attitude error's covariance itself, `σ² I`, so an error of angle `a` about
/// x (`δθ = (2 sin(a/2), 0, 0)`) has the attitude variance `σ²` and the NEES
/// `4 sin²(a/2)/σ²`: four times the additive case's, whose `J P Jᵀ` is `4σ² I`.
#[test]
fn an_error_state_attitude_is_held_to_its_rotation_error_covariance() {
    let s2 = 1e-4;
    let yaw90 = [0.5f64.sqrt(), 0.0, 0.0, 0.5f64.sqrt()];
    let cases: [([f64; 4], [f64; 4]); 3] = [
        ([1.0, 0.0, 0.0, 0.0], rot_x(0.02)),
        ([1.0, 0.0, 0.0, 0.0], rot_x(0.02).map(|v| -v)),
        (yaw90, crate::math::quat_mul(yaw90, rot_x(0.02))),
    ];
    let mut map = layout();
    map.parts[0] = Part::Attitude {
        offset: 0,
        truth: [0, 1, 2, 3],
        error_state: true,
    };
    let want = 4.0 * (0.01f64).sin().powi(2) / s2;
    for (qt, qe) in cases {
        let x: Vec<f64> = qe.iter().chain(&[0.0; 6]).copied().collect();
        let truth: Vec<f64> = qt.iter().chain(&[0.0; 6]).copied().collect();
        let p = |i: usize, j: usize| if i == j && i > 0 { s2 } else { 0.0 };
        let (e, c) = map.error(&x, &p, &|k| truth[k]);
        for k in 0..3 {
            assert_eq!(c[(k, k)], s2, "{qt:?} {qe:?}: attitude variance {k}");
        }
        let got = mahalanobis(&e, c);
        assert!(
            (got - want).abs() < 1e-9 * want,
            "{qt:?} {qe:?}: {got} against {want}"
        );
    }
}

/// The error-state twin's NEES maps its δθ block as it is (no 4×4 quaternion block to
/// map): on the same run it must agree with the additive filter's, which estimates the
/// same attitude as accurately (RMS 0.861° against 0.866° on the demo) — a mean attitude
/// NEES within 10 % and the same 18 degrees of freedom. (Read through the additive map, the
/// twin's zero `q_0` row made the mean attitude NEES about 6e12.)
#[test]
fn the_error_state_twin_has_the_nees_of_the_additive_filter() {
    let run = |name: &'static str| {
        let mut s = crate::experiments::Scenario {
            filter: name,
            ..demo(1)
        };
        s.profile = parse_profile("rest:2+box:1", 1).expect("profile");
        let (_, c) = run_builtin_checked(&s).expect("runs");
        (c.dof, c.summary(5.0))
    };
    let (dof, additive) = run("tracking");
    let (dof_es, twin) = run("tracking_es");
    assert_eq!((dof, dof_es), (18, 18));
    let mean = |s: &Summary| s.attitude.as_ref().expect("attitude NEES").mean;
    let (a, b) = (mean(&additive), mean(&twin));
    assert!((b / a - 1.0).abs() < 0.1, "attitude NEES {b} against {a}");
}

/// The scenario of spec `name` on `estc simulate`'s default sensors (the calibration
/// specs on [`crate::experiments::calibration_sensors`], sphere fit first, as their
/// experiments), box ×1, scored after 20 s, with the run config `config`.
fn twin(name: &'static str, config: &str) -> crate::experiments::Scenario {
    let calib = ["calibration", "gyro_calibration"].contains(&name);
    let base = if calib {
        crate::experiments::calibration(name, 1)
    } else {
        crate::experiments::Scenario {
            filter: name,
            ..demo(1)
        }
    };
    crate::experiments::Scenario {
        profile: parse_profile("box:1", 1).expect("profile"),
        config: crate::run::RunConfig::from_toml(config).expect("config"),
        ..base
    }
}

/// Mean NIS per degree of freedom of each sensor of `name`'s twin run.
fn mean_nis(name: &'static str, config: &str) -> Vec<(String, f64)> {
    let s = twin(name, config);
    let mut f = crate::filter::by_name(name).expect("filter");
    let info = crate::spec::SpecInfo::for_filter(&*f);
    let (sim, plan) = crate::experiments::prepare(&s, &mut *f, &info).expect("plan");
    let mut rec = Recorder::new(&*f, &sim.truth);
    crate::run::run_observed(&mut *f, &sim.log, &plan, &mut |_, _| {}, &mut rec).expect("runs");
    rec.out
        .summary(s.score_from)
        .nis
        .into_iter()
        .map(|(n, st)| (n, st.mean))
        .collect()
}

/// A sensor whose mean NIS under the default tuning is outside [0.5, 2] on the
/// simulator (README, *Consistency*): its spec, its sensor, the run-config lines that
/// remove the cause, and the value the cause predicts when there is a formula.
struct Exception {
    spec: &'static str,
    sensor: &'static str,
    cause: &'static str,
    predicted: Option<f64>,
}

/// `2R / (q·Te + 2R)`: a random walk of density `q` whose slack `q·Te` per tick dwarfs
/// the measurement's variance `R` lets the update follow the measurement, so the
/// innovation is the difference of two noises (`2R`, the simulated motion's change per
/// tick is far smaller) while its predicted variance is about `q·Te + 2R`.
fn slack(r: f64, q: f64) -> f64 {
    2.0 * r / (q * 0.04 + 2.0 * r)
}

const Q_W: &str = "q_w = 1e-3";
const Q_A: &str = "q_a = 0.1";

/// The documented exceptions: the gyro of every spec with the rate random walk of density
/// 1 (`R` = 1e-4: 0.0050); the accelerometer of the specs whose `a` is a random walk of
/// density 1 and observed by it (`R` = 0.01: 0.33; the error-state twin `tracking_es`
/// as its additive spec); the AHRS's accelerometer, whose variance 0.04 also holds
/// a hovering vehicle's accelerations, against the simulator's 0.01 (0.25); the GPS
/// velocity of the localisation filters (`localisation_guarded` too, measured 0.31 as
/// `localisation`), whose velocity is driven by the same loose `a`
/// between 1 Hz fixes (no formula: checked by its cure).
fn exceptions() -> Vec<Exception> {
    let mut out = Vec::new();
    for spec in crate::filter::names() {
        let f = crate::filter::by_name(spec).expect("filter");
        if f.param("q_w").is_some() {
            let predicted = Some(slack(1e-4, 1.0));
            out.push(Exception {
                spec,
                sensor: "gyro",
                cause: Q_W,
                predicted,
            });
        }
    }
    for spec in [
        "tracking",
        "tracking_es",
        "calibration",
        "gyro_calibration",
        "full",
    ] {
        let predicted = Some(slack(0.01, 1.0));
        out.push(Exception {
            spec,
            sensor: "accel",
            cause: Q_A,
            predicted,
        });
    }
    let predicted = Some(0.01 / 0.04);
    out.push(Exception {
        spec: "ahrs",
        sensor: "accel",
        cause: "r_accel = 0.01",
        predicted,
    });
    for spec in ["localisation", "localisation_guarded", "tracking_split"] {
        out.push(Exception {
            spec,
            sensor: "gps_vel",
            cause: Q_A,
            predicted: None,
        });
    }
    out
}

/// Every shipped spec on its simulator twin (box ×1, after 20 s): each sensor's mean NIS
/// is within [0.5, 2] or a documented exception — below 0.5, within 20 % of the value
/// its cause predicts (measured: gyro 0.0055, +10 %; accelerometers 0.295–0.30, −11 %;
/// the AHRS's 0.256, +2.5 %: the formulas neglect the update's own variance and the
/// attitude coupling) — and the run config removing the causes brings every sensor into
/// [0.5, 2] (measured: 0.62 for the localisation's GPS velocity to 1.21 for GPS positions).
#[test]
fn the_default_tuning_is_consistent_with_the_simulator_except_where_documented() {
    let ex = exceptions();
    for spec in crate::filter::names() {
        let mine: Vec<&Exception> = ex.iter().filter(|e| e.spec == spec).collect();
        for (sensor, nis) in mean_nis(spec, "") {
            match mine.iter().find(|e| e.sensor == sensor) {
                None => assert!((0.5..=2.0).contains(&nis), "{spec} {sensor}: {nis}"),
                Some(e) => {
                    assert!(
                        nis < 0.5,
                        "{spec} {sensor}: {nis} is no longer an exception"
                    );
                    if let Some(p) = e.predicted {
                        assert!(
                            (nis / p - 1.0).abs() < 0.2,
                            "{spec} {sensor}: {nis} against {p}"
                        );
                    }
                }
            }
        }
        let mut cure = String::from("[params]\n");
        for c in dedup(mine.iter().map(|e| e.cause)) {
            cure.push_str(c);
            cure.push('\n');
        }
        for (sensor, nis) in mean_nis(spec, &cure) {
            assert!(
                (0.5..=2.0).contains(&nis),
                "{spec} {sensor} with {cure}: {nis}"
            );
        }
    }
}

fn dedup<'a>(v: impl Iterator<Item = &'a str>) -> Vec<&'a str> {
    let mut v: Vec<&str> = v.collect();
    v.sort_unstable();
    v.dedup();
    v
}

/// Four seeds of a short demo on rayon pools of one and of two threads: the same bits
/// (each run is seeded by its own seed, the runs are collected and summed in seed order).
/// With 4 runs it takes 0.5 s in the test profile.
/// The average NEES's band narrows as `χ²(N·n)/N`.
#[test]
fn monte_carlo_is_the_same_whatever_the_number_of_threads() {
    let mut s = demo(1);
    s.profile = parse_profile("rest:2+flight:20", 1).expect("profile");
    s.score_from = 5.0;
    let seeds = [1, 2, 3, 4];
    let on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| montecarlo::montecarlo(&s, &seeds, None))
            .expect("runs")
    };
    let (one, two) = (on(1), on(2));
    assert_eq!(one.runs, 4);
    let bits = |m: &montecarlo::MonteCarlo| -> Vec<u64> {
        m.nees
            .iter()
            .chain(&m.attitude_nees)
            .map(|v| v.to_bits())
            .collect()
    };
    assert_eq!(bits(&one), bits(&two));
    // Everything else (the NIS `inside` is NaN, so not `==`): Rust prints f64 exactly.
    assert_eq!(format!("{one:?}"), format!("{two:?}"));
    let single = chi2::band(18.0).expect("band");
    let nees = one.nees().expect("nees");
    assert!(nees.band.0 > single.0 && nees.band.1 < single.1, "{nees:?}");
    assert!(one.report("short demo").contains("| NEES | 18 |"));
    let e = montecarlo::montecarlo(&s, &[], None).expect_err("no seeds");
    assert!(e.contains("at least one seed"), "{e}");
}
