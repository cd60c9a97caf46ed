//! The report's experiments (MODEL.md, "The experiments of chapter 3") as scenarios: a
//! motion profile, sensors, a filter and a run configuration; [`run_scenario`] simulates,
//! runs and scores one. [`demo`] is `estc demo`'s scenario.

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
    let schedule = s.config.apply(&mut *f)?;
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
    }
}
