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
use estimator_runtime::filter::by_name;
use estimator_runtime::run::{run, RunConfig, RunResult};
use estimator_runtime::sim::{parse_profile, simulate, Sensors};

fn outcome(profile: &str, config: &str) -> Outcome {
    let mut s = demo(1);
    // The report fused every sample (see `Scenario::gates`).
    s.gates = false;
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

/// Test 5's rows: accelerometer y and magnetometer x, y only (critically observable).
const TEST5_ROWS: &str = "disable = [\"accel_x\", \"accel_z\", \"mag_z\"]";

/// Attitude RMS over the last `secs` seconds of a run of `profile` with test 5's rows.
fn test5_tail_rms(profile: &str, secs: f64) -> f64 {
    let mut s = demo(1);
    s.profile = parse_profile(profile, 1).expect("profile");
    s.config = RunConfig::from_toml(TEST5_ROWS).expect("config");
    let total: f64 = s.profile.iter().map(|m| m.duration()).sum();
    s.score_from = total - secs;
    run_scenario(&s).expect("runs").score.attitude_rms_deg
}

/// Test 5 (accel y + mag x,y converge only with rich motion), as far as it holds here.
/// With the default initialisation (the true identity attitude, variance 0.1, bias
/// variance 1e-3) the filter first wanders off (97° after 10 s: three scalar rows leave
/// the attitude weakly constrained while the prior is wide), then the box profile
/// repeated four times (342 s) pulls it back — errors at 40 s intervals [°]:
/// 1.1, 163, 17, 22, 11, 3.4, 2.6, 1.9, 2.3 — while the same duration of spins about z
/// never recovers (165–180° throughout). Bounds: the last 100 s under 5° for the box
/// (a converged filter here stays at 1–3.5°), over 90° for the spins (a random attitude
/// is 126° off on average).
#[test]
fn test5_accel_y_mag_xy_converge_only_with_rich_motion() {
    let rich = test5_tail_rms("box:4", 100.0);
    let poor = test5_tail_rms(
        "rest:2+spin:z+spin:z+spin:z+spin:z+spin:z+spin:z+spin:z+spin:z+rest:20",
        100.0,
    );
    assert!(rich < 5.0, "box ×4: {rich:.2}°");
    assert!(poor > 90.0, "spins: {poor:.2}°");
}

/// The report's timing for test 5: converged "from about 35 s on". Not reproduced, so
/// ignored. Measured at seed 1, attitude RMS after 35 s of one box profile (87 s):
/// default initialisation 96°; initial attitude 15° off about (1,1,1) (q = [0.985, 0.1,
/// 0.1, 0.1], variance 0.1) 1.7° (it converges, 2.6° at 30 s) — but 15° off about
/// (−1,1,−1) 118° and 30° off in yaw 102°, and the spins about z converge from the same
/// (1,1,1) start too (2.3°). Convergence depends on the initial error more than on the
/// motion, and with a wide prior it takes 3–4 box repetitions (≈ 200–290 s), not 35 s.
/// The report's observer may differ in tuning (its initial variances and process noises
/// for this test are not given in MODEL.md).
#[test]
#[ignore = "not reproduced: convergence takes ≈ 200 s of box motion, not 35 s (see doc)"]
fn test5_report_timing_converged_from_35_s() {
    let mut s = demo(1);
    s.profile = parse_profile("box:1", 1).expect("profile");
    s.config = RunConfig::from_toml(TEST5_ROWS).expect("config");
    s.score_from = 35.0;
    let o = run_scenario(&s).expect("runs");
    assert!(o.score.attitude_rms_deg < 5.0, "{:?}", o.score);
}

/// A GPS receiver that jumps 50 m north at 30 s and stays there (a datum switch, a
/// multipath lock) puts every later position sample outside the 5σ gate. Gated for ever,
/// the filter dead-reckons away from its only position aiding; with the lock-out
/// recovery (the gate reopened after 5 s of rejections) it follows the receiver again
/// and its position samples fit the gate once more.
#[test]
fn a_gate_lock_out_is_recovered_after_the_timeout() {
    let sim = simulate(
        &parse_profile("box:1", 1).expect("profile"),
        &Sensors::default(),
        1,
    )
    .expect("simulates");
    let mut log = sim.log.clone();
    let gps = log
        .sensors
        .iter()
        .position(|s| s == "gps_pos")
        .expect("a GPS");
    for s in log
        .samples
        .iter_mut()
        .filter(|s| s.sensor == gps && s.t >= 30.0)
    {
        s.v[0] += 50.0;
    }
    let run_with = |timeout: &str| {
        let mut f = by_name("tracking").expect("tracking");
        let config = RunConfig::from_toml(&format!("gate_timeout = {timeout}")).expect("config");
        let plan = config.apply(&mut *f).expect("plan");
        run(&mut *f, &log, &plan, &mut |_, _| {}).expect("runs")
    };
    let gps_x = |r: &RunResult| {
        r.rows
            .iter()
            .find(|s| s.name == "gps_pos_x")
            .cloned()
            .expect("row")
    };
    // North position at the end, against the receiver's (truth + 50 m).
    let north_error = |r: &RunResult| {
        let estimate = r.estimates.series("r_0").expect("r_0");
        let truth = sim.truth.series("r_0").expect("truth r_0");
        estimate[estimate.len() - 1] - (truth[truth.len() - 1] + 50.0)
    };

    let locked = run_with("inf");
    let (row, error) = (gps_x(&locked), north_error(&locked));
    eprintln!("locked: {row:?}, north error {error:.1} m");
    assert!(row.gated >= 50, "{row:?}");
    assert_eq!(row.reopened, 0, "{row:?}");
    assert!(
        error.abs() > 20.0,
        "locked out, yet {error:.1} m from the receiver"
    );

    let recovered = run_with("5");
    let (row, error) = (gps_x(&recovered), north_error(&recovered));
    eprintln!("recovered: {row:?}, north error {error:.1} m");
    assert!(row.reopened > 0, "{row:?}");
    assert!(row.gated <= 10, "gated for more than the timeout: {row:?}");
    assert!(error.abs() < 5.0, "{error:.1} m from the receiver");
}
