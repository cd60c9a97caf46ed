//! The report's tests 1–5 (chapter 3, MODEL.md) as observability cases of the tracking
//! spec along the simulated box profile (87 s, seed 1), each with the coordinates the
//! report says are unobservable; the quaternion's norm projected out; bad options refused.

use super::source::{trajectory, Source};
use super::verdict::{verdict, Verdict};
use super::{analyse, Analysis, Options};

fn tracking() -> estimator_spec::model::Estimator {
    let source = crate::filter::builtin_source("tracking").expect("tracking");
    estimator_spec::parse_str("tracking.est", source).expect("checks")
}

fn analysis(rows: &str, profile: &str) -> Analysis {
    let spec = tracking();
    let (traj, log) = trajectory(&spec, &Source::Profile(profile, 1)).expect("simulates");
    let rows = rows.split(',').map(str::to_owned).collect();
    let opts = Options {
        rows,
        ..Options::default()
    };
    analyse(&spec, &traj, &log, &opts).expect("analyses")
}

fn verdicts(a: &Analysis) -> Vec<Verdict> {
    a.windows
        .iter()
        .map(|w| verdict(w, &a.coords, a.options.weak))
        .collect()
}

const GPS: &str = "gps_pos,gps_vel";

/// Tests 1–5's rows (with the tracking spec's GPS, which the experiments keep on) and the
/// coordinates unobservable over the whole run and in every 5 s window: none with the
/// gyro (test 1, 2), gyro r's bias without gyro r (test 3), every gyro bias without the
/// gyro (tests 4, 5). Exact: those biases enter no chosen row (their Gramian columns are
/// zero), and every other coordinate is seen.
#[test]
fn the_report_tests_1_to_5_find_the_expected_unobservable_states() {
    let cases: [(&str, &str, &[&str]); 5] = [
        ("1", "gyro,accel,mag", &[]),
        ("2", "gyro,accel_x,accel_y,mag_x,mag_y", &[]),
        ("3", "gyro_x,gyro_y,accel_x,accel_y,mag_x,mag_y", &["b_g_2"]),
        (
            "4",
            "accel_x,accel_y,mag_x,mag_y",
            &["b_g_0", "b_g_1", "b_g_2"],
        ),
        ("5", "accel_y,mag_x,mag_y", &["b_g_0", "b_g_1", "b_g_2"]),
    ];
    for (test, rows, hidden) in cases {
        let a = analysis(&format!("{rows},{GPS}"), "box:1");
        let whole = verdict(&a.whole, &a.coords, a.options.weak);
        assert_eq!(whole.unobservable, hidden, "test {test}: {whole:?}");
        assert!(whole.mixed.is_empty(), "test {test}: {whole:?}");
        assert_eq!(whole.rank, 18 - hidden.len(), "test {test}");
        for v in verdicts(&a) {
            assert_eq!(v.unobservable, hidden, "test {test}: {v:?}");
        }
    }
}

/// The attitude's marginal σ (what a window knows of each rotation angle, the rest
/// unknown; relative to the prior σ) over the 5 s windows of test 5's rows with the GPS.
fn attitude_marginals(a: &Analysis) -> Vec<f64> {
    let idx: Vec<usize> = ["q_rot_n", "q_rot_e", "q_rot_d"]
        .iter()
        .map(|n| a.coords.iter().position(|c| c == n).expect("angle"))
        .collect();
    verdicts(a)
        .iter()
        .flat_map(|v| idx.iter().map(|&i| v.marginal[i]).collect::<Vec<_>>())
        .collect()
}

/// Test 5 (accelerometer y, magnetometer x, y) against its explanation in the report
/// ("critically observable", attitude lost with a poorer motion). Measured at seed 1,
/// 5 s windows:
/// - with the tracking spec's GPS (which pins the acceleration), the attitude is locally
///   observable in every window of the box profile and of the spins about z alike: its
///   marginal σ is at least 13.8 (box) and 14.1 (spins) times the prior's. So the linearised
///   model shows no rank loss along the poor motion: test 6's divergence is not a local
///   one (three scalar rows for three angles admit several attitudes; the filter,
///   started with a wide prior, can settle on another);
/// - without the GPS (the report's orientation-only sensors), the accelerometer's one row
///   cannot tell a tilt from a horizontal acceleration: a direction mixing the east
///   acceleration with the attitude (≈ 0.94 a_1 + 0.30 q_rot_d + 0.15 q_rot_n) is weak or
///   unobservable in every window of the box profile. The heading's marginal σ is below
///   the prior's (< 1) in 17 of the 18 windows (0, unobservable, in 3 of them) and 2.2 in
///   the other (30–35 s): the attitude is known only in the window of the richest motion.
///
/// Bounds: attitude marginals above 5 with the GPS (a third of the least measured); without it,
/// the heading's below 1 in at least three quarters of the windows and below 5 in all.
#[test]
fn test5_attitude_is_locally_observable_with_the_gps_and_weak_without() {
    for profile in ["box:1", "rest:2+spin:z+spin:z"] {
        let a = analysis(&format!("accel_y,mag_x,mag_y,{GPS}"), profile);
        let least = attitude_marginals(&a)
            .into_iter()
            .fold(f64::INFINITY, f64::min);
        eprintln!("test 5 with GPS, {profile}: least attitude marginal σ {least:.2}");
        assert!(least > 5.0, "{profile}: attitude marginal σ {least}");
    }
    let a = analysis("accel_y,mag_x,mag_y", "box:1");
    let d = a
        .coords
        .iter()
        .position(|c| c == "q_rot_d")
        .expect("q_rot_d");
    let yaw: Vec<f64> = verdicts(&a).iter().map(|v| v.marginal[d]).collect();
    eprintln!("test 5 without GPS, q_rot_d marginal σ per window: {yaw:.3?}");
    let weak = yaw.iter().filter(|&&m| m < 1.0).count();
    assert!(4 * weak >= 3 * yaw.len(), "{yaw:?}");
    assert!(yaw.iter().all(|&m| m < 5.0), "{yaw:?}");
}

/// The quaternion appears as three rotation angles, never as `q_0..q_3` or a norm
/// direction; with every row every coordinate is observable.
#[test]
fn the_quaternion_norm_is_projected_out() {
    let a = analysis("gyro,accel,mag,gps_pos,gps_vel", "box:1");
    assert!(a
        .coords
        .iter()
        .all(|c| !c.starts_with("q_") || c.starts_with("q_rot_")));
    assert_eq!(a.quaternions, ["q"]);
    assert_eq!(verdict(&a.whole, &a.coords, 1.0).rank, a.coords.len());
    let text = super::text::render(&a);
    assert!(text.contains("its norm is a constraint"), "{text}");
}

/// An unknown row and a bad window are errors that say what was expected.
#[test]
fn bad_options_are_refused_with_what_was_expected() {
    let spec = tracking();
    let (traj, log) = trajectory(&spec, &Source::Profile("rest:1", 1)).expect("simulates");
    let with = |rows: &[&str], window: f64| {
        let opts = Options {
            rows: rows.iter().map(|r| (*r).to_owned()).collect(),
            window,
            weak: 1.0,
        };
        analyse(&spec, &traj, &log, &opts).map(|_| ()).unwrap_err()
    };
    let e = with(&["gyro_w"], 5.0);
    assert!(
        e.contains("`gyro_w` is no row of `tracking`") && e.contains("gyro_x"),
        "{e}"
    );
    let e = with(&[], 0.0);
    assert!(e.contains("--window: 0 is not a positive duration"), "{e}");
    let e = trajectory(&spec, &Source::Profile("box:x", 1)).unwrap_err();
    assert!(e.starts_with("--profile:"), "{e}");
}

/// The squared norm of the projection of `v` (unit, scaled coordinates) onto `w`'s
/// unobservable subspace: 1 when `v` is unobservable.
fn hidden_fraction(w: &super::Window, v: &nalgebra::DVector<f64>) -> f64 {
    let max = w.sigma.last().copied().unwrap_or(0.0);
    let nulls = w
        .sigma
        .iter()
        .take_while(|&&s| s <= super::verdict::RELATIVE_ZERO * max)
        .count();
    let null = w.directions.columns(0, nulls);
    (null.transpose() * v).norm_squared()
}

/// With the magnetometer alone, the rotation about the field (m_ned: 63° below north) is
/// unobservable by construction, along any motion: checked in every window of the box
/// profile, whose turns move the field through the body axes. The step's frame taken from
/// the model's own prediction keeps it exact (hidden fraction above 0.999; taken from the
/// truth's next quaternion instead, the Euler step's mismatch made it weak, σ 0.01–0.1).
#[test]
fn the_rotation_about_the_field_is_unobservable_with_the_magnetometer_alone() {
    let a = analysis("mag", "box:1");
    let dip = 63f64.to_radians();
    let mut v = nalgebra::DVector::zeros(a.coords.len());
    for (name, c) in [("q_rot_n", dip.cos()), ("q_rot_d", dip.sin())] {
        v[a.coords.iter().position(|n| n == name).expect("angle")] = c;
    }
    for w in a.windows.iter().chain([&a.whole]) {
        let f = hidden_fraction(w, &v);
        assert!(f > 0.999, "{:.0}–{:.0} s: {f}", w.from, w.to);
    }
}
