//! The report's experiments (MODEL.md, "The experiments of chapter 3") as scenarios: a
//! motion profile, sensors, a filter and a run configuration; [`run_scenario`] simulates,
//! runs and scores one. [`demo`] is `estc demo`'s scenario.

use crate::calib::{fit_accel, readings};
use crate::filter::by_name;
use crate::run::{run, RunConfig, RunResult};
use crate::score::{score, Score};
use crate::sim::{box_profile, simulate, Motion, Sensors, Simulation};

/// One experiment.
#[derive(Clone, Debug)]
pub struct Scenario {
    pub name: String,
    /// Built-in filter name.
    pub filter: &'static str,
    pub profile: Vec<Motion>,
    pub sensors: Sensors,
    pub config: RunConfig,
    pub seed: u64,
    /// Scoring starts here [s].
    pub score_from: f64,
    /// Calibrate the accelerometer by a sphere fit of the simulated log and give the
    /// filter the result (`S_a` or `K_a`, and `beta_a`), as a user would.
    pub accel_sphere_fit: bool,
}

/// A scenario's simulation, run and score.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub sim: Simulation,
    pub result: RunResult,
    pub score: Score,
}

/// Simulates, runs and scores `s`.
pub fn run_scenario(s: &Scenario) -> Result<Outcome, String> {
    let sim = simulate(&s.profile, &s.sensors, s.seed)?;
    let mut f = by_name(s.filter).ok_or_else(|| format!("no built-in filter `{}`", s.filter))?;
    let mut config = s.config.clone();
    if s.accel_sphere_fit {
        let fit = fit_accel(&readings(&sim.log, "accel"), s.sensors.g0)
            .map_err(|e| format!("accelerometer sphere fit: {e}"))?;
        config.params.extend(fit.params_for(&*f));
    }
    let schedule = config.apply(&mut *f)?;
    let result = run(
        &mut *f,
        &sim.log,
        &schedule,
        s.config.tick.as_deref(),
        s.config.timing,
        &mut |_, _| {},
    )?;
    let score = score(&result.estimates, &sim.truth, s.score_from)?;
    Ok(Outcome { sim, result, score })
}

/// `estc demo`: the box profile twice, the tracking filter with every sensor, scored
/// after 20 s.
pub fn demo(seed: u64) -> Scenario {
    Scenario {
        name: "demo: box profile, tracking, all sensors".into(),
        filter: "tracking",
        profile: box_profile(2),
        sensors: Sensors::default(),
        config: RunConfig::default(),
        seed,
        score_from: 20.0,
        accel_sphere_fit: false,
    }
}

/// The sensors of the calibration experiments (tests 10–11): the default sensors with
/// injected gyro gains (+2 %, −3 %, +1.5 %) and misalignments (0.2–0.6°, within the
/// calibration specs' 0.6° prior), accelerometer gains (+3 %, −2 %, +1 %), misalignments
/// (≈0.3°) and bias (0.1–0.2 m/s²), constant biases (no drift: the report's calibration
/// runs are short).
pub fn calibration_sensors() -> Sensors {
    let mut s = Sensors::default();
    s.gyro.s = [
        [1.02, 0.004, -0.006],
        [-0.003, 0.97, 0.005],
        [0.008, -0.004, 1.015],
    ];
    s.gyro.bias_walk = 0.0;
    s.accel.s = [
        [1.03, 0.005, -0.004],
        [0.006, 0.98, 0.005],
        [-0.005, 0.004, 1.01],
    ];
    s.accel.bias = [0.15, -0.1, 0.2];
    s
}

/// Test 10/11's scenario: the box profile four times (the report's calibration runs),
/// [`calibration_sensors`], the calibration filter `filter` (`gyro_calibration` or
/// `calibration`), scored after 20 s.
pub fn calibration(filter: &'static str, seed: u64) -> Scenario {
    Scenario {
        name: format!("calibration: box ×4, {filter}"),
        filter,
        profile: box_profile(4),
        sensors: calibration_sensors(),
        config: RunConfig::default(),
        seed,
        score_from: 20.0,
        accel_sphere_fit: true,
    }
}
