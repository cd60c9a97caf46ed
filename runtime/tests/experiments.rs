//! The experiments of the report's chapter 3 (MODEL.md) on simulated data: the tracking
//! filter, the box profile once (87 s), the same tuning, sensors switched off one by one.
//! Thresholds (measured values at seed 1 in brackets, for scale):
//! - "very faithful" (test 1): attitude RMS after 20 s < 1.5° [0.83°] — the spec's Euler
//!   attitude step lags by about Te/2·|w|, ≈ 0.9° at the box's RMS rate while turning, so
//!   1.5° is that floor with margin; final gyro-bias error < 0.1°/s [≤ 0.03°/s], a tenth
//!   of the injected ~1°/s.
//! - "as good" (tests 2, 9): within 0.3° RMS of test 1 [+0.07°, −0.01°].
//! - "unobservable" (tests 3, 4): the bias variance ends at least 90% of its initial 1e-3
//!   (no information, only process noise added) [1.0e-3], while an observed bias variance
//!   shrinks more than 100-fold [1e-3 → 9e-7].
//! - "degrades" (test 3): rate-r RMS error > 5× rate-p's [0.19 vs 0.01 rad/s].
//! - "poor but observable" (test 4): attitude RMS between 3× test 1's and 15° [6.9°].
//! - "diverges" (test 6): attitude RMS > 30° [169°] (a consistent filter stays at a few °).

use estimator_runtime::experiments::{demo, run_scenario, Outcome};
use estimator_runtime::run::RunConfig;
use estimator_runtime::sim::parse_profile;

fn outcome(profile: &str, config: &str) -> Outcome {
    let mut s = demo(1);
    s.profile = parse_profile(profile, 1).expect("profile");
    s.config = RunConfig::from_toml(config).expect("config");
    run_scenario(&s).expect("runs")
}

const INIT_BIAS_VAR: f64 = 1e-3;

#[test]
fn test1_all_sensors_converge_fast_and_faithfully() {
    let o = outcome("box:1", "");
    assert!(o.score.attitude_rms_deg < 1.5, "{:?}", o.score);
    for e in o.score.bias_error {
        assert!(e.abs().to_degrees() < 0.1, "{:?}", o.score);
    }
    for v in o.score.bias_var_last {
        assert!(v < INIT_BIAS_VAR / 100.0, "{:?}", o.score);
    }
}

#[test]
fn tests2_and_9_fewer_or_alternating_axes_are_as_good() {
    let base = outcome("box:1", "").score.attitude_rms_deg;
    let cases = [
        ("test 2: accel x,y + mag x,y", "disable = [\"accel_z\", \"mag_z\"]"),
        (
            "test 9: one accelerometer axis per tick",
            "[schedule]\naccel_x = { every = 3, phase = 0 }\naccel_y = { every = 3, phase = 2 }\naccel_z = { every = 3, phase = 1 }",
        ),
    ];
    for (name, cfg) in cases {
        let o = outcome("box:1", cfg);
        assert!(
            o.score.attitude_rms_deg < base + 0.3,
            "{name}: {:.3}° vs {base:.3}°",
            o.score.attitude_rms_deg
        );
    }
    // Test 9 fuses each accelerometer axis on one tick in three.
    let o = outcome("box:1", cases[1].1);
    let accel_x = o
        .result
        .rows
        .iter()
        .find(|r| r.name == "accel_x")
        .expect("row");
    let ticks = o.result.ticks;
    assert_eq!(accel_x.accepted + accel_x.not_due, ticks);
    assert!(accel_x.accepted.abs_diff(ticks / 3) <= 1);
}

#[test]
fn test3_without_gyro_r_its_bias_is_unobservable_and_r_degrades() {
    let o = outcome("box:1", "disable = [\"gyro_z\"]");
    let s = &o.score;
    assert!(s.bias_var_last[2] >= 0.9 * INIT_BIAS_VAR, "{s:?}");
    assert!(s.bias_var_last[0] < INIT_BIAS_VAR / 100.0, "{s:?}");
    assert!(s.rate_rms[2] > 5.0 * s.rate_rms[0], "{s:?}");
}

#[test]
fn test4_without_gyros_attitude_is_poor_but_observable() {
    let base = outcome("box:1", "").score.attitude_rms_deg;
    let o = outcome("box:1", "disable = [\"gyro\"]");
    let s = &o.score;
    assert!(
        s.attitude_rms_deg > 3.0 * base && s.attitude_rms_deg < 15.0,
        "{s:?}"
    );
    for v in s.bias_var_last {
        assert!(v >= 0.9 * INIT_BIAS_VAR, "{s:?}");
    }
}

#[test]
fn test6_accel_y_mag_xy_diverges_with_a_poor_motion() {
    let o = outcome(
        "rest:5+spin:z",
        "disable = [\"accel_x\", \"accel_z\", \"mag_z\"]",
    );
    assert!(o.score.attitude_rms_deg > 30.0, "{:?}", o.score);
}
