//! Where `estc observe`'s trajectory comes from: a motion profile simulated (the truth at
//! every IMU tick, the log's sample times), or a sensor log the spec is run on (its
//! estimate at every tick, the log's sample times).

use std::path::Path;

use estimator_spec::model::Estimator;

use crate::log::{read_log, BadRows, SensorLog, Table};
use crate::run::{run, RunConfig};
use crate::sim::{parse_profile, simulate, Sensors};
use crate::spec::{is_builtin, SpecInfo};

/// A trajectory's source.
#[derive(Clone, Debug)]
pub enum Source<'a> {
    /// `estc simulate --profile P --seed N`'s truth and log (the default sensors).
    Profile(&'a str, u64),
    /// A log the spec runs on (default run config); the estimate is the trajectory.
    Log(&'a Path),
}

/// The trajectory (one row per tick) and the log whose samples the rows fuse.
pub fn trajectory(spec: &Estimator, source: &Source) -> Result<(Table, SensorLog), String> {
    match source {
        Source::Profile(p, seed) => {
            let motions = parse_profile(p, *seed).map_err(|e| format!("--profile: {e}"))?;
            let sim = simulate(&motions, &Sensors::default(), *seed)?;
            Ok((sim.truth, sim.log))
        }
        Source::Log(file) => {
            let (log, _) = read_log(file, BadRows::Fail).map_err(|e| e.to_string())?;
            let builtin = is_builtin(spec)
                .then(|| crate::filter::by_name(&spec.name))
                .flatten();
            let mut f = builtin.unwrap_or_else(|| crate::filter::interpreted(spec));
            let plan = RunConfig::default().apply_with(&mut *f, &SpecInfo::of(spec))?;
            let result = run(&mut *f, &log, &plan, &mut |_, _| {})?;
            Ok((result.estimates, log))
        }
    }
}
