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
//!
//! Tests 5 and 5b (the gyro off) and the real-data twins of tests 6–9: see their docs.

use estimator_runtime::cost::ops_per_second;
use estimator_runtime::experiments::{
    demo, report_scenarios, run_scenario, Outcome, TEST5_DISABLE,
};
use estimator_runtime::filter::by_name;
use estimator_runtime::log::{SensorLog, Table};
use estimator_runtime::run::{run, RunConfig, RunResult};
use estimator_runtime::score::score;
use estimator_runtime::sim::{box_profile, parse_profile, simulate, Sensors};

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

/// The scenario of `estc experiments` named `slug` (`report_scenarios`), run.
fn report_run(slug: &str) -> Outcome {
    let all = report_scenarios().expect("scenarios");
    let (_, s) = all.into_iter().find(|(k, _)| *k == slug).expect("slug");
    run_scenario(&s).expect("runs")
}

/// Test 5 as the report ran it: accelerometer y and magnetometer x, y, the gyro off
/// ("critically observable", converging from about 35 s with a rich motion). Not
/// reproduced: on the box profile four times (342 s) the attitude RMS over the last 100 s
/// is 81.5° at seed 1 (a random attitude is 126° off on average), and no tuning tried
/// converges: the attitude's initial variance 0.01 or 0.001 (81.5°), the rates' noise
/// density 0.1 (159°) or 10 (126°). `estc observe` says why
/// (`observe::tests::test5_attitude_is_locally_observable_with_the_gps_and_weak_without`):
/// with the GPS the rows are locally observable in every window, so the failure is not a
/// rank loss but the nonlinear problem (three rows for three angles and three unknown
/// rates); without the GPS a direction mixing tilt and horizontal acceleration is weak or
/// unobservable in every window. Bound: over 30° (a filter that converged stays at a few degrees).
#[test]
fn test5_without_gyros_the_box_motion_does_not_converge_here() {
    let o = report_run("test5");
    assert!(o.score.attitude_rms_deg > 30.0, "{:?}", o.score);
}

/// The report's timing for test 5 (the gyro off): converged "from about 35 s on". Not
/// reproduced (the box profile four times does not converge either, see
/// `test5_without_gyros_the_box_motion_does_not_converge_here`), so ignored.
#[test]
#[ignore = "not reproduced: test 5 without gyros does not converge here (see doc)"]
fn test5_report_timing_converged_from_35_s() {
    let mut s = demo(1);
    s.gates = false;
    s.profile = parse_profile("box:1", 1).expect("profile");
    s.config = RunConfig::from_toml(TEST5_DISABLE).expect("config");
    s.score_from = 35.0;
    let o = run_scenario(&s).expect("runs");
    assert!(o.score.attitude_rms_deg < 5.0, "{:?}", o.score);
}

/// Test 5b as the report ran it (Graphique 6: the poorer motion, the gyro off), which
/// the report says diverges. Here the spins about z are the richer motion for these rows
/// (the accelerometer's y axis turns through north and east, which tells a tilt from a
/// horizontal acceleration; see `estc observe`): attitude RMS after 20 s 8.76° at seed 1,
/// against the 81.5° of test 5. Bound: under 20°, not diverged (test 5: over 30°).
#[test]
fn test5b_without_gyros_the_spins_do_not_diverge_here() {
    let o = report_run("test5b");
    assert!(o.score.attitude_rms_deg < 20.0, "{:?}", o.score);
}

/// The attitude RMS [°] of `o` over 5 s to `5 + secs` s.
fn early_attitude_rms(o: &Outcome, secs: f64) -> f64 {
    let mut est = o.result.estimates.clone();
    let keep: Vec<bool> = est.t.iter().map(|&t| t <= 5.0 + secs).collect();
    let mut k = keep.iter();
    est.rows.retain(|_| *k.next().unwrap_or(&false));
    est.t.retain(|&t| t <= 5.0 + secs);
    score(&est, &o.sim.truth, 5.0)
        .expect("score")
        .attitude_rms_deg
}

/// The real-data twins of tests 6–9 (the box profile twice, the gyro's and
/// accelerometer's gains, misalignments and biases of `real_box_sensors`, the
/// accelerometer sphere-fitted). Measured at seed 1, attitude RMS after 20 s and over
/// 5–15 s [°], arithmetic per second of log (`cost::ops_per_second`):
///
/// | test | rows | RMS | 5–15 s | ops/s |
/// |---|---|---|---|---|
/// | 6 | all | 2.32 | 2.36 | 160,441 |
/// | 7 | mag z off | 2.46 | 2.39 | 155,868 |
/// | 8 | accel z, mag z off | 2.55 | 2.15 | 135,314 |
/// | 9 | mag z off, accelerometer axes alternating | 2.47 | 2.26 | 114,759 |
///
/// The floor of ≈ 2.3° is the unmodelled gyro gains (up to 3 %) and misalignments, which
/// the tracking filter takes as S_g = I. Test 9 saves 41,109 operations a second against
/// test 7 (−26 %; `predict`, 25 times a second, is most of the rest). Test 8's "slower
/// convergence" is not reproduced: the filter starts at the true attitude, and its early
/// error is no larger than test 7's (2.15° against 2.39°). Bounds: test 6 under 4° ("well
/// estimated"); tests 7, 8 and 9 within 0.5° of test 6 ("good"); test 9 below 0.8 of test
/// 7's arithmetic (measured 0.74).
#[test]
fn tests6_to_9_real_data_twins() {
    let runs: Vec<Outcome> = ["test6", "test7", "test8", "test9"]
        .iter()
        .map(|s| report_run(s))
        .collect();
    let rms: Vec<f64> = runs.iter().map(|o| o.score.attitude_rms_deg).collect();
    let early: Vec<f64> = runs.iter().map(|o| early_attitude_rms(o, 10.0)).collect();
    let seconds = box_profile(2).iter().map(|m| m.duration()).sum::<f64>();
    let ops: Vec<f64> = runs
        .iter()
        .map(|o| ops_per_second("tracking", &o.result, seconds).expect("ops"))
        .collect();
    eprintln!("tests 6-9: RMS {rms:.3?}, 5-15 s {early:.3?}, ops/s {ops:.0?}");
    assert!(rms[0] < 4.0, "{rms:?}");
    assert!(rms[1..].iter().all(|r| *r < rms[0] + 0.5), "{rms:?}");
    assert!(ops[3] < 0.8 * ops[1], "{ops:?}");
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

// ---- issue 14: fast IMUs, late GPS, a disturbed magnetometer ----

/// A run of the shipped filter `name` on `log` with the run config `config`.
fn run_on(name: &str, log: &SensorLog, config: &str) -> RunResult {
    let mut f = by_name(name).expect("filter");
    let plan = RunConfig::from_toml(config)
        .expect("config")
        .apply(&mut *f)
        .expect("plan");
    run(&mut *f, log, &plan, &mut |_, _| {}).expect("runs")
}

/// The tracking filter's attitude RMS after 20 s on `profile` simulated with its IMU at
/// `hz` (the same noise density at any rate), under `config`: the mean over seeds 1–4.
fn attitude_at_rate(profile: &str, hz: f64, config: &str) -> f64 {
    let sensors = Sensors::default().at_imu_rate(hz).expect("rate");
    let mut sum = 0.0;
    for seed in 1..=4 {
        let p = parse_profile(profile, seed).expect("profile");
        let sim = simulate(&p, &sensors, seed).expect("sim");
        let r = run_on("tracking", &sim.log, config);
        sum += score(&r.estimates, &sim.truth, 20.0)
            .expect("score")
            .attitude_rms_deg;
    }
    sum / 4.0
}

/// The tracking filter tuned at 25 Hz on the same motion sampled at 25 and 250 Hz (the
/// 250 Hz IMU √10 times noisier per sample, the same density). Attitude RMS after 20 s,
/// mean over seeds 1–4 [°] (a single 100 s window at rest varies by ±25% from seed to
/// seed: the yaw wanders slowly between magnetometer corrections):
///
/// | IMU | rest 120 s | box ×2 |
/// |---|---|---|
/// | 25 Hz | 0.793 | 0.832 |
/// | 250 Hz, `imu = "scale"` (default) | 0.677 | 0.566 |
/// | 250 Hz, `imu = "average"` | 0.790 | 0.830 |
/// | 250 Hz, `imu = "per_sample"` (before issue 14) | 10.4 | 3.11 |
///
/// Averaged, the 250 Hz filter is the 25 Hz one within 0.5%, at rest and in motion.
/// Scaled, within 20% at rest (−15%) and better in motion (−32%): its attitude is
/// integrated at 4 ms, not 40 ms (the Euler step's lag is the 25 Hz run's floor while
/// turning), so its bound in motion is "no worse than 25 Hz". Fusing every sample with
/// the 25 Hz variance trusts the IMU ten times too much: 13 times the error at rest.
/// Bounds: within 20% (the issue's), per sample more than 1.2 times worse.
#[test]
fn a_filter_tuned_at_25_hz_keeps_its_tuning_on_a_250_hz_imu() {
    let within = |a: f64, b: f64| (a / b - 1.0).abs() < 0.2;
    for (profile, scale_in_motion) in [("rest:120", false), ("box:2", true)] {
        let slow = attitude_at_rate(profile, 25.0, "");
        let scaled = attitude_at_rate(profile, 250.0, "");
        let averaged = attitude_at_rate(profile, 250.0, "imu = \"average\"");
        let raw = attitude_at_rate(profile, 250.0, "imu = \"per_sample\"");
        eprintln!("{profile}: 25 Hz {slow:.3}°, 250 Hz scaled {scaled:.3}°, averaged {averaged:.3}°, per sample {raw:.3}°");
        assert!(
            within(averaged, slow),
            "{profile}: averaged {averaged}° vs {slow}°"
        );
        if scale_in_motion {
            assert!(scaled <= slow, "{profile}: scaled {scaled}° vs {slow}°");
        } else {
            assert!(
                within(scaled, slow),
                "{profile}: scaled {scaled}° vs {slow}°"
            );
        }
        assert!(raw > 1.2 * slow, "{profile}: per sample {raw}° vs {slow}°");
    }
}

/// RMS of the position and velocity error of `est` against `truth` after 20 s.
fn position_velocity_rms(est: &Table, truth: &Table) -> (f64, f64) {
    let rms = |block: &str| {
        let (mut sum, mut n) = (0.0, 0usize);
        for (row, &t) in est.rows.iter().zip(&est.t).filter(|(_, &t)| t >= 20.0) {
            for i in 0..3 {
                let name = format!("{block}_{i}");
                let (c, tc) = (
                    est.column(&name).expect("est"),
                    truth.column(&name).expect("truth"),
                );
                let e = row[c] - truth.at(tc, t).expect("truth at t");
                sum += e * e;
            }
            n += 1;
        }
        (sum / n as f64).sqrt()
    };
    (rms("r"), rms("v"))
}

/// The simulator delivers each GPS fix 0.2 s after its time. Over two random 60 s flights
/// (seeds 1–6), the tracking filter fusing the fixes as current, and at their own time
/// (`[delay]`, the fusion horizon), position and velocity RMS after 20 s, mean over the
/// seeds [m, m/s]:
///
/// | GPS (σ position, velocity) | as current | at their time | ratio |
/// |---|---|---|---|
/// | the simulator's (2 m, 0.2 m/s) | 1.22, 0.262 | 1.03, 0.226 | 0.85, 0.88 |
/// | EKF2-like (0.5 m, 0.1 m/s) | 0.77, 0.225 | 0.38, 0.159 | 0.53, 0.74 |
///
/// Per seed the noisy GPS's ratios are 0.67–0.94 (position) and 0.67–1.04 (velocity: one
/// seed 4% worse, the lag of 0.2 s at 1–2 m/s being small beside σ = 2 m), the better
/// GPS's 0.32–0.69 and 0.53–0.94; the seeds' scatter gives the means a standard error of
/// about 0.05. Bounds: the mean ratios below 0.93 and 0.95 for the noisy GPS, 0.65 and
/// 0.85 for the better one (the measured means plus 1.5–2 standard errors, each more
/// than two standard errors below 1), and every seed of the better GPS improved in both.
#[test]
fn a_late_gps_fused_at_its_own_time_beats_fusing_it_as_current() {
    let late = "[delay]\ngps_pos = 0.2\ngps_vel = 0.2";
    for (pos, vel, bound_r, bound_v) in [(2.0, 0.2, 0.93, 0.95), (0.5, 0.1, 0.65, 0.85)] {
        let mut sensors = Sensors::default();
        (sensors.gps_pos_noise, sensors.gps_vel_noise) = (pos, vel);
        let tuning = format!(
            "[params]\nr_gps_pos = {}\nr_gps_vel = {}\n",
            pos * pos,
            vel * vel
        );
        let (mut ratio_r, mut ratio_v) = (0.0, 0.0);
        for seed in 1..=6 {
            let profile = parse_profile("rest:5+flight:60+flight:60", seed).expect("profile");
            let sim = simulate(&profile, &sensors, seed).expect("sim");
            let now = run_on("tracking", &sim.log, &tuning);
            let then = run_on("tracking", &sim.log, &format!("{tuning}{late}"));
            let (r0, v0) = position_velocity_rms(&now.estimates, &sim.truth);
            let (r1, v1) = position_velocity_rms(&then.estimates, &sim.truth);
            eprintln!("GPS σ {pos} m, {vel} m/s, seed {seed}: as current {r0:.3} m {v0:.3} m/s, at its time {r1:.3} m {v1:.3} m/s");
            let fixes = sim
                .log
                .samples
                .iter()
                .filter(|s| sim.log.sensors[s.sensor].starts_with("gps"))
                .count();
            assert_eq!(
                then.late_fused as usize, fixes,
                "every fix fused at its time"
            );
            if pos < 1.0 {
                assert!(
                    r1 < r0 && v1 < v0,
                    "seed {seed}: {r1} vs {r0} m, {v1} vs {v0} m/s"
                );
            }
            ratio_r += r1 / r0 / 6.0;
            ratio_v += v1 / v0 / 6.0;
        }
        eprintln!("GPS σ {pos} m: mean ratios {ratio_r:.3} (position), {ratio_v:.3} (velocity)");
        assert!(
            ratio_r < bound_r && ratio_v < bound_v,
            "{ratio_r} {ratio_v}"
        );
    }
}

/// The AHRS spec with its magnetometer replaced by the 3-axis model (the tracking
/// filters' `dcm(q) * m_ned`, variance 1e-3), run by the interpreter, and its info.
fn three_axis_ahrs() -> (
    Box<dyn estimator_runtime::filter::DynFilter + Send>,
    estimator_runtime::spec::SpecInfo,
) {
    let source = estimator_runtime::filter::builtin_source("ahrs").expect("ahrs");
    let start = source.find("measurement mag:").expect("the mag block");
    let three_axis = "measurement mag: vec3 {\n    model = dcm(q) * m_ned;\n    variance = 1e-3;\n    gate = 25;\n}\n";
    let text = format!("{}{three_axis}", &source[..start]);
    let spec = estimator_spec::parse_str("ahrs3.est", &text).expect("checks");
    let info = estimator_runtime::spec::SpecInfo::of(&spec);
    (estimator_runtime::filter::interpreted(&spec), info)
}

/// The tilt error of `est` against `truth` [°] (RMS, max) over `from..=to`: the angle
/// between the estimated and the true vertical in body axes (roll and pitch, whatever the
/// heading — the Euler roll and pitch of the error rotation mix in the heading error when
/// the body is pitched, as in the box's turns about y).
fn tilt_error(est: &Table, truth: &Table, from: f64, to: f64) -> (f64, f64) {
    let q = |t: &Table| -> Vec<usize> {
        (0..4)
            .map(|i| t.column(&format!("q_{i}")).expect("q"))
            .collect()
    };
    let down = |q: [f64; 4]| {
        let [a, b, c, d] = q;
        let n = a * a + b * b + c * c + d * d;
        [
            2.0 * (b * d - a * c) / n,
            2.0 * (c * d + a * b) / n,
            (a * a - b * b - c * c + d * d) / n,
        ]
    };
    let (qe, qt) = (q(est), q(truth));
    let (mut sum, mut max, mut n) = (0.0, 0.0f64, 0usize);
    for (row, &t) in est.rows.iter().zip(&est.t) {
        if !(from..=to).contains(&t) {
            continue;
        }
        let e = down([0, 1, 2, 3].map(|i| row[qe[i]]));
        let g = down([0, 1, 2, 3].map(|i| truth.at(qt[i], t).expect("truth")));
        let c: f64 = e.iter().zip(&g).map(|(x, y)| x * y).sum();
        let angle = c.clamp(-1.0, 1.0).acos().to_degrees();
        (sum, max, n) = (sum + angle * angle, max.max(angle), n + 1);
    }
    ((sum / n as f64).sqrt(), max)
}

/// A magnetic disturbance of half the Earth's field (east and up, 30–60 s: the field
/// turned by 30°) on the box profile, the AHRS with its heading-only magnetometer and the
/// same AHRS with the 3-axis one. Tilt error RMS (max) [°], measured at seed 1:
///
/// | AHRS magnetometer | before (20–30 s) | during (30–62 s) | after (65–87 s) |
/// |---|---|---|---|
/// | heading only (shipped) | 0.19 (0.49) | 0.20 (0.50) | 0.35 (0.79) |
/// | 3-axis `dcm(q) * m_ned` | 0.18 (0.42) | 1.19 (1.93) | 0.60 (1.21) |
///
/// (The heading itself is pulled by the disturbance either way: 33° RMS during it for the
/// heading-only filter.) Bounds: heading only, the tilt during the disturbance within
/// 0.1° of its tilt before (measured +0.01°: the disturbance does not reach it); the
/// 3-axis filter's more than three times the heading-only one's (measured six times).
#[test]
fn a_heading_only_magnetometer_keeps_roll_and_pitch_through_a_disturbance() {
    let sim = simulate(&box_profile(1), &Sensors::disturbed(), 1).expect("sim");
    let heading = run_on("ahrs", &sim.log, "");
    let (mut f, info) = three_axis_ahrs();
    let plan = RunConfig::default()
        .apply_with(&mut *f, &info)
        .expect("plan");
    let three = run(&mut *f, &sim.log, &plan, &mut |_, _| {}).expect("runs");
    let windows = [(20.0, 30.0), (30.0, 62.0), (65.0, 87.0)];
    let tilts = |r: &RunResult| windows.map(|(a, b)| tilt_error(&r.estimates, &sim.truth, a, b));
    let (h, t) = (tilts(&heading), tilts(&three));
    eprintln!(
        "tilt RMS, max [°] before, during, after the disturbance: heading only {h:?}, 3-axis {t:?}"
    );
    assert!(h[1].0 < h[0].0 + 0.1, "heading only: {h:?}");
    assert!(t[1].0 > 3.0 * h[1].0, "3-axis {t:?} vs heading only {h:?}");
}

/// The localisation spec's delay rows (the report's eq. 27/28: the late fix expressed in
/// the present state, `r − T v + T²/2 a`, `v − T a`) fed with the simulator's late GPS
/// (`[feed]`), against its plain rows fused as current and at their own time (the
/// fusion horizon). Mean over seeds 1–6 of two 60 s flights, position and velocity RMS
/// after 20 s [m, m/s]:
///
/// | GPS (σ) | plain rows as current | delay rows | plain rows at their time |
/// |---|---|---|---|
/// | the simulator's (2 m, 0.2 m/s) | 1.27, 0.628 | 1.09, 0.675 | 1.09, 0.689 |
/// | EKF2-like (0.5 m, 0.1 m/s) | 0.78, 0.411 | 0.43, 0.411 | 0.42, 0.425 |
///
/// For this linear filter with no IMU the delay rows and the horizon agree within 3% in
/// position (the delay rows are the horizon's re-prediction written into the model, less
/// the process noise over T); neither helps its velocity, which between fixes is the
/// random walk's. Bounds: the two within 5% of each other in position, both at least 10%
/// (noisy GPS; measured 14%) and 40% (better GPS; measured 45%) below the plain rows.
#[test]
fn the_localisation_delay_rows_fed_the_late_gps_do_what_the_horizon_does() {
    for (pos, vel, gain) in [(2.0, 0.2, 0.9), (0.5, 0.1, 0.6)] {
        let mut sensors = Sensors::default();
        (sensors.gps_pos_noise, sensors.gps_vel_noise) = (pos, vel);
        let (p2, v2) = (pos * pos, vel * vel);
        let configs = [
            format!("[params]\nr_gps_pos = {p2}\nr_gps_vel = {v2}"),
            format!("[params]\nr_gps_pos_delayed = {p2}\nr_gps_vel_delayed = {v2}\n[feed]\ngps_pos_delayed = \"gps_pos\"\ngps_vel_delayed = \"gps_vel\""),
            format!("[params]\nr_gps_pos = {p2}\nr_gps_vel = {v2}\n[delay]\ngps_pos = 0.2\ngps_vel = 0.2"),
        ];
        let mut mean = [(0.0, 0.0); 3];
        for seed in 1..=6 {
            let profile = parse_profile("rest:5+flight:60+flight:60", seed).expect("profile");
            let sim = simulate(&profile, &sensors, seed).expect("sim");
            for (m, config) in mean.iter_mut().zip(&configs) {
                let r = run_on("localisation", &sim.log, config);
                let (er, ev) = position_velocity_rms(&r.estimates, &sim.truth);
                (m.0, m.1) = (m.0 + er / 6.0, m.1 + ev / 6.0);
            }
        }
        eprintln!("localisation, GPS σ {pos} m: as current, delay rows, at their time {mean:?}");
        let [now, rows, horizon] = mean;
        assert!((rows.0 / horizon.0 - 1.0).abs() < 0.05, "{mean:?}");
        assert!(
            rows.0 < gain * now.0 && horizon.0 < gain * now.0,
            "{mean:?}"
        );
    }
}

/// The orientation sub-filter's log: `sim`'s, with the true NED acceleration as its input
/// `a_in` at every tick (what the localisation sub-filter would hand it).
fn with_true_acceleration(sim: &estimator_runtime::sim::Simulation) -> SensorLog {
    let mut log = sim.log.clone();
    let cols: Vec<usize> = (0..3)
        .map(|i| sim.truth.column(&format!("a_{i}")).expect("a"))
        .collect();
    for (row, &t) in sim.truth.rows.iter().zip(&sim.truth.t) {
        log.push(t, "a_in", [row[cols[0]], row[cols[1]], row[cols[2]]]);
    }
    log.sort_by_time();
    log
}

/// The 40-, 9- and 10-state filters in closed loop on simulated data (no gate, as the
/// report's experiments). Measured at seed 1:
/// - `full` (40 states), box ×2 with the calibration sensors (gains, misalignments and
///   biases injected): attitude RMS after 20 s 1.18°, final gyro-bias errors ≤ 0.05°/s;
/// - `localisation` (9 states), two 60 s flights, the default GPS (2 m, 0.2 m/s): position
///   and velocity RMS after 20 s 1.18 m and 0.61 m/s;
/// - `orientation` (10 states), box ×1, the true acceleration as its input: attitude RMS
///   after 20 s 0.75°, final gyro-bias errors ≤ 0.03°/s.
///
/// Bounds: the attitude filters as test 1 (1.5°, the Euler step's ≈ 0.9° lag while
/// turning with margin; biases within 0.1°/s, a tenth of the injected); localisation
/// within the GPS's own σ in position (2 m) and under 1 m/s in velocity (the acceleration
/// random walk lags the flight between 1 Hz fixes: 0.63 m/s mean over six seeds in
/// `the_localisation_delay_rows_fed_the_late_gps_do_what_the_horizon_does`).
#[test]
fn the_40_9_and_10_state_filters_close_the_loop() {
    let ungated = "[gate]\ngyro = inf\naccel = inf\nmag = inf\ngps_pos = inf\ngps_vel = inf";
    let full = {
        let sim = simulate(
            &box_profile(2),
            &estimator_runtime::experiments::calibration_sensors(),
            1,
        )
        .expect("sim");
        let r = run_on("full", &sim.log, ungated);
        score(&r.estimates, &sim.truth, 20.0).expect("score")
    };
    let loc = {
        let p = parse_profile("rest:5+flight:60+flight:60", 1).expect("profile");
        let sim = simulate(&p, &Sensors::default(), 1).expect("sim");
        let r = run_on(
            "localisation",
            &sim.log,
            "[gate]\ngps_pos = inf\ngps_vel = inf",
        );
        position_velocity_rms(&r.estimates, &sim.truth)
    };
    let ori = {
        let sim = simulate(&box_profile(1), &Sensors::default(), 1).expect("sim");
        let r = run_on(
            "orientation",
            &with_true_acceleration(&sim),
            "[gate]\ngyro = inf\naccel = inf\nmag = inf",
        );
        score(&r.estimates, &sim.truth, 20.0).expect("score")
    };
    eprintln!("full {full:?}\nlocalisation {loc:?}\norientation {ori:?}");
    for (name, s) in [("full", &full), ("orientation", &ori)] {
        assert!(s.attitude_rms_deg < 1.5, "{name}: {s:?}");
        assert!(
            s.bias_error.iter().all(|e| e.abs().to_degrees() < 0.1),
            "{name}: {s:?}"
        );
    }
    assert!(loc.0 < 2.0 && loc.1 < 1.0, "localisation: {loc:?}");
}
