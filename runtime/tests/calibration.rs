//! Calibration on simulated data with known injected values: the sphere fits (the
//! report's SPHEREMAG, SPHEREACC, the dip angle) and the calibration observers of tests
//! 10–11 (`gyro_calibration`, `calibration`) on the box profile repeated four times.
//!
//! Bounds and why:
//! - Sphere fits: every fitted value within 5 of the fit's own standard errors (from
//!   `(JᵀJ)⁻¹`, scaled by the residual variance) of the injected value, and those errors
//!   small in absolute terms (gains to 0.1 %, biases to 0.02 m/s², centre to 1 % of the
//!   radius) — the fit's model is exactly the simulated sensor's here.
//! - Dip angle: within 0.5° of the injected 63°. Each magnetometer reading is paired with
//!   the nearest accelerometer reading (≤ 20 ms apart); at the box's 72°/s peak rate the
//!   pair's angle can be off by up to 1.4°, with either sign, so the mean is much closer.
//! - Observers: gyro gains (injected +2 %, −3 %, +1.5 %) within 0.3 % — a tenth of the
//!   largest offset, about 3 of the filter's final standard deviations (≈ 0.1 %);
//!   gyro misalignments and biases within 3 final standard deviations of the filter
//!   (a consistent filter), and those deviations at most a quarter of the prior ones
//!   (the terms are observed, not left at their prior). The accelerometer misalignments
//!   of `calibration` get 4σ and a final deviation below 1/2.5 of the prior one (they are
//!   observed only through the tilt, more weakly than the gyro terms): its `K_a` and `beta_a` come from the diagonal sphere fit,
//!   which ignores the misalignments and is off by ≈ 2.5 of its standard errors, an
//!   error the filter's covariance does not know about.
//!   Measured at seed 1 (for scale): gain errors ≤ 0.05 %, misalignment errors ≤ 2.5σ
//!   (≤ 0.005), bias errors ≤ 0.8σ, accelerometer misalignments ≤ 2.9σ.

use estimator_runtime::calib::{dip_angle, fit_accel, fit_mag, readings};
use estimator_runtime::experiments::{calibration, calibration_sensors, run_scenario, Outcome};
use estimator_runtime::sim::{box_profile, simulate};

#[test]
fn sphere_fits_recover_injected_gains_biases_and_the_dip() {
    let mut sensors = calibration_sensors();
    // The sphere fits' models: diagonal accelerometer gains, an isotropic magnetometer
    // (field norm 0.48 in sensor units) with a hard-iron offset.
    for i in 0..3 {
        for j in 0..3 {
            if i != j {
                sensors.accel.s[i][j] = 0.0;
            }
        }
    }
    let rho = 0.48;
    sensors.mag.s = [[rho, 0.0, 0.0], [0.0, rho, 0.0], [0.0, 0.0, rho]];
    sensors.mag.bias = [0.12, -0.07, 0.3];
    sensors.mag.noise *= rho;
    let sim = simulate(&box_profile(1), &sensors, 5).expect("simulates");

    let acc = fit_accel(&readings(&sim.log, "accel"), sensors.g0).expect("accel fit");
    for i in 0..3 {
        let (k, b) = (sensors.accel.s[i][i], sensors.accel.bias[i]);
        assert!((acc.gain[i] - k).abs() < 5.0 * acc.gain_se[i], "{acc:?}");
        assert!((acc.gain[i] - k).abs() < 1e-3, "{acc:?}");
        assert!((acc.bias[i] - b).abs() < 5.0 * acc.bias_se[i], "{acc:?}");
        assert!((acc.bias[i] - b).abs() < 0.02, "{acc:?}");
    }
    // The residual RMS is the accelerometer noise.
    assert!((acc.rms / sensors.accel.noise - 1.0).abs() < 0.1, "{acc:?}");

    let mag = fit_mag(&readings(&sim.log, "mag")).expect("mag fit");
    for i in 0..3 {
        let c = sensors.mag.bias[i];
        assert!(
            (mag.centre[i] - c).abs() < 5.0 * mag.centre_se[i],
            "{mag:?}"
        );
        assert!((mag.centre[i] - c).abs() < 0.01 * rho, "{mag:?}");
    }
    assert!((mag.radius - rho).abs() < 5.0 * mag.radius_se, "{mag:?}");

    let (dip, pairs) = dip_angle(&sim.log, &acc, mag.centre, 0.02).expect("dip");
    assert!(pairs > 500, "{pairs}");
    assert!(
        (dip.to_degrees() - 63.0).abs() < 0.5,
        "{}",
        dip.to_degrees()
    );
}

/// The last estimate, its standard deviation and the truth of column `c`.
fn final_value(o: &Outcome, c: &str) -> (f64, f64, f64) {
    let e = &o.result.estimates;
    let t = &o.sim.truth;
    let (Some(last), Some(tl)) = (e.rows.last(), t.rows.last()) else {
        panic!("empty run");
    };
    let col = |tab: &estimator_runtime::log::Table, n: &str| {
        tab.column(n).unwrap_or_else(|| panic!("no column {n}"))
    };
    (
        last[col(e, c)],
        last[col(e, &format!("var_{c}"))].sqrt(),
        tl[col(t, c)],
    )
}

/// Checks the gyro calibration terms of `o`; the prior standard deviations of `s_g` are
/// √1e-3 (diagonal) and √1e-4 (off-diagonal), of `b_g` √1e-3 (the specs' `init_var`).
fn check_gyro_terms(o: &Outcome) {
    for i in 0..9 {
        let c = format!("s_g_{i}");
        let (est, sd, truth) = final_value(o, &c);
        let err = (est - truth).abs();
        let diagonal = i % 4 == 0;
        let prior = if diagonal { 1e-3_f64 } else { 1e-4 }.sqrt();
        assert!(sd < prior / 4.0, "{c}: sd {sd} vs prior {prior}");
        if diagonal {
            assert!(err < 3e-3, "{c}: gain {est} vs {truth}");
        } else {
            assert!(err < 3.0 * sd, "{c}: {est} vs {truth}, sd {sd}");
        }
    }
    for i in 0..3 {
        let c = format!("b_g_{i}");
        let (est, sd, truth) = final_value(o, &c);
        assert!(sd < 1e-3_f64.sqrt() / 4.0, "{c}: sd {sd}");
        assert!(
            (est - truth).abs() < 3.0 * sd,
            "{c}: {est} vs {truth}, sd {sd}"
        );
    }
}

#[test]
fn test10_gyro_calibration_recovers_gyro_gains_misalignments_and_biases() {
    let o = run_scenario(&calibration("gyro_calibration", 1)).expect("runs");
    check_gyro_terms(&o);
    // The tracking quality is kept while calibrating (test 1's 1.5°).
    assert!(o.score.attitude_rms_deg < 1.5, "{:?}", o.score);
}

#[test]
fn test11_calibration_also_recovers_the_accelerometer_misalignments() {
    let o = run_scenario(&calibration("calibration", 1)).expect("runs");
    check_gyro_terms(&o);
    for i in 0..6 {
        let c = format!("l_a_{i}");
        let (est, sd, truth) = final_value(&o, &c);
        assert!(sd < 1e-4_f64.sqrt() / 2.5, "{c}: sd {sd}");
        assert!(
            (est - truth).abs() < 4.0 * sd,
            "{c}: {est} vs {truth}, sd {sd}"
        );
    }
    assert!(o.score.attitude_rms_deg < 1.5, "{:?}", o.score);
}

/// The gyro calibration experiments of the report's tests 11–13 (`estc experiments`):
/// 11 with the accelerometer's and magnetometer's vertical axes off, 12 and 13 their
/// real-data twins (the gyro bias drifting). The same checks as test 10: every gyro gain,
/// misalignment and bias known to a quarter of its prior σ and within 3σ of the truth.
#[test]
fn tests11_to_13_gyro_calibration_with_fewer_axes_and_real_data_twins() {
    let all = estimator_runtime::experiments::report_scenarios().expect("scenarios");
    for slug in ["test11", "test12", "test13"] {
        let (_, s) = all.iter().find(|(k, _)| *k == slug).expect("slug");
        let o = run_scenario(s).expect("runs");
        check_gyro_terms(&o);
        assert!(o.score.attitude_rms_deg < 1.5, "{slug}: {:?}", o.score);
    }
}

/// The largest final error of the gyro misalignments (`s_g` off the diagonal) of a run,
/// and the largest ratio of an error to its element's final σ.
fn misalignment_error(o: &Outcome) -> (f64, f64) {
    let (mut err, mut ratio) = (0.0f64, 0.0f64);
    for i in [1, 2, 3, 5, 6, 7] {
        let (est, sd, truth) = final_value(o, &format!("s_g_{i}"));
        err = err.max((est - truth).abs());
        ratio = ratio.max((est - truth).abs() / sd);
    }
    (err, ratio)
}

/// Test 10's gyro misalignments (injected 0.003–0.008): how far they are identified.
/// Measured at seed 1, the largest error of the six and its ratio to the element's own
/// final σ: box ×4 (342 s) 0.0047 (2.7σ), box ×12 (1030 s) 0.0031 (3.0σ; σ ≈ 0.001).
/// The error follows the filter's σ down as the run grows (≈ 1/√T): the misalignments
/// are observable but weakly — `estc observe` finds each one unobservable in the windows
/// without a turn about its axis (half of the 20 s windows of the box profile) and known
/// three times less well than the gains when seen (marginal σ ≈ 10 against ≈ 32 per
/// window); and the rates' random walk (1 rad/s/√s) leaves little of the attitude's
/// information to them. Neither a slower rate walk (0.1 or 0.01: the same 0.0047–0.0052
/// at box ×4, attitude worse) nor an aligned accelerometer (0.0043) identifies them
/// faster. Bounds: box ×12's error below 0.8 of box ×4's (measured 0.66), and every error
/// within 4σ of the filter's own σ at both lengths.
#[test]
fn test10_gyro_misalignments_converge_slowly_with_the_run_length() {
    let runs: Vec<(f64, f64)> = [4, 12]
        .iter()
        .map(|&n| {
            let s = estimator_runtime::experiments::Scenario {
                profile: estimator_runtime::sim::box_profile(n),
                ..calibration("gyro_calibration", 1)
            };
            misalignment_error(&run_scenario(&s).expect("runs"))
        })
        .collect();
    eprintln!(
        "gyro misalignment error (largest, ratio to σ): box ×4 {:?}, box ×12 {:?}",
        runs[0], runs[1]
    );
    assert!(runs[1].0 < 0.8 * runs[0].0, "{runs:?}");
    assert!(runs.iter().all(|r| r.1 < 4.0), "{runs:?}");
}
