//! The report's experiments (MODEL.md, "The experiments of chapter 3") as scenarios: a
//! motion profile, sensors, a filter and a run configuration; [`run_scenario`] simulates,
//! runs and scores one. [`demo`] is `estc demo`'s scenario.

use crate::calib::{fit_accel, readings};
use crate::consistency::{Consistency, Recorder};
use crate::filter::{by_name, interpreted, DynFilter};
use crate::run::{run, run_observed, RunConfig, RunResult};
use crate::score::{score, Score};
use crate::sim::{box_profile, simulate, Motion, Sensors, Simulation};
use crate::spec::SpecInfo;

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
    /// Whether the spec's default innovation gates apply. The report's experiments fused
    /// every sample (no gate); a weakly observed run (test 5) drifts out of a 5σ gate and
    /// only the lock-out recovery brings it back, which is not what they measure.
    pub gates: bool,
}

/// A scenario's simulation, run and score.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub sim: Simulation,
    pub result: RunResult,
    pub score: Score,
}

/// `s`'s built-in filter (spec defaults) and its spec's info.
pub fn builtin_filter(s: &Scenario) -> Result<(Box<dyn DynFilter + Send>, SpecInfo), String> {
    let f = by_name(s.filter).ok_or_else(|| format!("no built-in filter `{}`", s.filter))?;
    let info = SpecInfo::for_filter(&*f);
    Ok((f, info))
}

/// Simulates, runs and scores `s` with its built-in filter.
pub fn run_scenario(s: &Scenario) -> Result<Outcome, String> {
    let (f, info) = builtin_filter(s)?;
    run_scenario_with(s, f, &info)
}

/// Simulates, runs and scores `s` with the filter `f` of a spec with `info` (a user's
/// spec in place of the scenario's built-in filter).
pub fn run_scenario_with(
    s: &Scenario,
    mut f: Box<dyn DynFilter + Send>,
    info: &SpecInfo,
) -> Result<Outcome, String> {
    let (sim, plan) = prepare(s, &mut *f, info)?;
    let result = run(&mut *f, &sim.log, &plan, &mut |_, _| {})?;
    let score = score(&result.estimates, &sim.truth, s.score_from)?;
    Ok(Outcome { sim, result, score })
}

/// [`run_scenario_with`], watched by a [`Recorder`]: the outcome and its consistency
/// (NEES against the simulated truth, NIS per sensor).
pub fn run_scenario_checked(
    s: &Scenario,
    mut f: Box<dyn DynFilter + Send>,
    info: &SpecInfo,
) -> Result<(Outcome, Consistency), String> {
    let (sim, plan) = prepare(s, &mut *f, info)?;
    let mut rec = Recorder::new(&*f, &sim.truth);
    let result = run_observed(&mut *f, &sim.log, &plan, &mut |_, _| {}, &mut rec)?;
    let checks = rec.out;
    let score = score(&result.estimates, &sim.truth, s.score_from)?;
    Ok((Outcome { sim, result, score }, checks))
}

/// [`run_scenario_checked`] with the scenario's built-in filter.
pub fn run_builtin_checked(s: &Scenario) -> Result<(Outcome, Consistency), String> {
    let (f, info) = builtin_filter(s)?;
    run_scenario_checked(s, f, &info)
}

/// `s`'s simulation and the plan of its run config for `f` (gates off unless
/// `s.gates`, the sphere fit's calibration applied when asked).
pub(crate) fn prepare(
    s: &Scenario,
    f: &mut dyn DynFilter,
    info: &SpecInfo,
) -> Result<(Simulation, crate::run::Plan), String> {
    let sim = simulate(&s.profile, &s.sensors, s.seed)?;
    let mut config = s.config.clone();
    if !s.gates {
        for m in f.measurements() {
            config
                .gate
                .entry(m.name.to_owned())
                .or_insert(f64::INFINITY);
        }
    }
    if s.accel_sphere_fit {
        let fit = fit_accel(&readings(&sim.log, "accel"), s.sensors.g0)
            .map_err(|e| format!("accelerometer sphere fit: {e}"))?;
        config.params.extend(fit.params_for(f));
    }
    let plan = config.apply_with(f, info)?;
    Ok((sim, plan))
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
        gates: true,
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
        gates: false,
    }
}

/// A scenario of the report's chapter 3 on the tracking filter: `profile` (see
/// [`crate::sim::parse_profile`]) and a run-config TOML text.
fn tracking(name: &str, profile: &str, config: &str, score_from: f64) -> Result<Scenario, String> {
    Ok(Scenario {
        name: name.to_owned(),
        profile: crate::sim::parse_profile(profile, 1)?,
        config: RunConfig::from_toml(config)?,
        score_from,
        gates: false,
        ..demo(1)
    })
}

/// The sensors of the real-data twins (tests 6–9, 12–13). The report's real-data error
/// magnitudes were in equations lost from its text (MODEL.md), so these are chosen: the
/// box's gyro and accelerometer with [`calibration_sensors`]' gains, misalignments and
/// biases (gyro bias 1.1–2.9°/s, drifting as in the default sensors), which the tracking
/// filter does not model except through the accelerometer's sphere fit.
pub fn real_box_sensors() -> Sensors {
    let mut s = calibration_sensors();
    s.gyro.bias_walk = Sensors::default().gyro.bias_walk;
    s
}

/// A real-data twin on the tracking filter: the box profile twice, [`real_box_sensors`],
/// the accelerometer calibrated by a sphere fit of the log, `config`'s rows.
fn twin(name: &str, config: &str) -> Result<Scenario, String> {
    Ok(Scenario {
        sensors: real_box_sensors(),
        accel_sphere_fit: true,
        ..tracking(name, "box:2", config, 20.0)?
    })
}

/// Test 5's rows: accelerometer y and magnetometer x, y, the gyro off (tests 5 and 5b).
pub const TEST5_DISABLE: &str = "disable = [\"gyro\", \"accel_x\", \"accel_z\", \"mag_z\"]";

/// Test 9's rows: the magnetometer's z off, one accelerometer axis per 40 ms tick.
pub const TEST9_CONFIG: &str = "disable = [\"mag_z\"]\n[schedule]\naccel_x = { every = 3, phase = 0 }\naccel_y = { every = 3, phase = 2 }\naccel_z = { every = 3, phase = 1 }";

/// What the report says of each experiment (chapter 3), next to the measurement in
/// `estc experiments`' table.
pub fn claim(slug: &str) -> &'static str {
    match slug {
        "test1" => "fast convergence, quaternion and rates very faithful",
        "test2" => "very good, identical to test 1",
        "test3" => "rate r degrades, attitude good, bias r unobservable",
        "test4" => "observable, very poor performance, gyro biases unobservable",
        "test5" => "critically observable: converges from about 35 s with rich motion",
        "test5b" => "poorer motion: unobservable, the filter diverges",
        "test6" => "(real data) orientation well estimated",
        "test7" => "(real data) mag z off: results good",
        "test8" => "(real data) accel z off too: slower convergence",
        "test9" => "(real data) one accelerometer axis per 40 ms: good, computation reduced",
        "test10" => "gyro biases, gains and misalignments converge to the injected values",
        "test11" => "accel x,y + mag x,y: very good, calibration terms converge",
        "test12" => "(real data) very satisfactory, asymptotic biases and misalignments",
        "test13" => "(real data) accel x,y + mag x,y: very satisfactory",
        _ => "(not in the report)",
    }
}

/// The gyro calibration experiments' rows of tests 11 and 13.
const VERTICALS_OFF: &str = "disable = [\"accel_z\", \"mag_z\"]";

/// Every experiment of the report that the integration tests check (tests 1–13 and the
/// 34-state calibration), in report order, with a short slug for file names.
pub fn report_scenarios() -> Result<Vec<(&'static str, Scenario)>, String> {
    let calib = |name: &str, config: &str, sensors: Sensors| -> Result<Scenario, String> {
        Ok(Scenario {
            name: name.into(),
            config: RunConfig::from_toml(config)?,
            sensors,
            ..calibration("gyro_calibration", 1)
        })
    };
    Ok(vec![
        (
            "test1",
            tracking("1: all sensors, box ×1", "box:1", "", 20.0)?,
        ),
        (
            "test2",
            tracking("2: accel x,y + mag x,y", "box:1", VERTICALS_OFF, 20.0)?,
        ),
        (
            "test3",
            tracking("3: no gyro r", "box:1", "disable = [\"gyro_z\"]", 20.0)?,
        ),
        (
            "test4",
            tracking("4: no gyro", "box:1", "disable = [\"gyro\"]", 20.0)?,
        ),
        (
            "test5",
            tracking(
                "5: accel y + mag x,y, no gyro, box ×4 (last 100 s)",
                "box:4",
                TEST5_DISABLE,
                242.0,
            )?,
        ),
        (
            "test5b",
            tracking(
                "5b: accel y + mag x,y, no gyro, spins about z",
                "rest:5+spin:z",
                TEST5_DISABLE,
                20.0,
            )?,
        ),
        ("test6", twin("6: real-data twin, box ×2, all sensors", "")?),
        (
            "test7",
            twin("7: real-data twin, mag z off", "disable = [\"mag_z\"]")?,
        ),
        (
            "test8",
            twin("8: real-data twin, accel z and mag z off", VERTICALS_OFF)?,
        ),
        (
            "test9",
            twin(
                "9: real-data twin, mag z off, one accelerometer axis per tick",
                TEST9_CONFIG,
            )?,
        ),
        (
            "test10",
            calib("10: gyro calibration, box ×4", "", calibration_sensors())?,
        ),
        (
            "test11",
            calib(
                "11: gyro calibration, accel x,y + mag x,y",
                VERTICALS_OFF,
                calibration_sensors(),
            )?,
        ),
        (
            "test12",
            calib(
                "12: gyro calibration, real-data twin",
                "",
                real_box_sensors(),
            )?,
        ),
        (
            "test13",
            calib(
                "13: gyro calibration, real-data twin, accel x,y + mag x,y",
                VERTICALS_OFF,
                real_box_sensors(),
            )?,
        ),
        (
            "calib34",
            Scenario {
                name: "34-state calibration (gyro + accelerometer), box ×4".into(),
                ..calibration("calibration", 1)
            },
        ),
    ])
}

/// `estc experiments`: runs [`report_scenarios`], writes each one's figures and its 3-D
/// replay page (`view.html`, [`crate::view`]) into `dir/<slug>/` and returns the Markdown
/// report, which links them. With `user`, only the experiments of
/// the built-in filter of the same estimator name run, with the user's spec in its place
/// (interpreted): the experiments that make sense for an edited copy of a shipped spec.
pub fn report(
    dir: &std::path::Path,
    user: Option<&estimator_spec::model::Estimator>,
) -> Result<String, String> {
    use std::fmt::Write as _;
    let mut scenarios = report_scenarios()?;
    if let Some(spec) = user {
        let known: Vec<&str> = scenarios.iter().map(|(_, s)| s.filter).collect();
        scenarios.retain(|(_, s)| s.filter == spec.name);
        if scenarios.is_empty() {
            return Err(format!(
                "no experiment uses an estimator named `{}`: they use {}; an edited copy of \
                 a shipped spec keeps its `estimator` name to take its experiments",
                spec.name,
                dedup(known).join(", ")
            ));
        }
    }
    let mut md = String::from(
        "# The experiments of the report's chapter 3\n\n\
         Simulated with `estimator-runtime` (seed 1), scored against the simulated truth. \
         Attitude errors are rotation angles; rates and biases in °/s. Thresholds and \
         their reasons: `runtime/tests/experiments.rs`, `runtime/tests/calibration.rs`.\n\n\
         | experiment | the report's claim | filter | ticks scored | attitude RMS [°] | attitude max [°] | \
         rate RMS p,q,r [°/s] | final bias error p,q,r [°/s] | final bias σ p,q,r [°/s] |\n\
         |---|---|---|---|---|---|---|---|---|\n",
    );
    let mut figures = String::new();
    let mut calib = String::new();
    let mut consistency = String::new();
    let deg3 = |v: [f64; 3], f: &dyn Fn(f64) -> f64| {
        v.iter()
            .map(|x| format!("{:.3}", f(*x).to_degrees()))
            .collect::<Vec<_>>()
            .join(", ")
    };
    for (slug, s) in scenarios {
        let (o, checks) = match user {
            Some(spec) => run_scenario_checked(&s, interpreted(spec), &SpecInfo::of(spec))?,
            None => run_builtin_checked(&s)?,
        };
        consistency_row(&mut consistency, &s, &checks);
        let sc = &o.score;
        let _ = writeln!(
            md,
            "| {} | {} | `{}` | {} | {:.3} | {:.3} | {} | {} | {} |",
            s.name,
            claim(slug),
            s.filter,
            sc.ticks,
            sc.attitude_rms_deg,
            sc.attitude_max_deg,
            deg3(sc.rate_rms, &|x| x),
            deg3(sc.bias_error, &|x| x),
            deg3(sc.bias_var_last, &f64::sqrt),
        );
        if let Some([g, m, l]) = calibration_errors(&o) {
            let l = if l.is_nan() {
                "—".into()
            } else {
                format!("{l:.5}")
            };
            let _ = writeln!(calib, "| {} | {g:.5} | {m:.5} | {l} |", s.name);
        }
        let sub = dir.join(slug);
        let (est, truth) = (&o.result.estimates, Some(&o.sim.truth));
        let files = crate::plot::plot_run_checked(est, truth, Some(&checks), &sub)?;
        let _ = writeln!(figures, "\n## {}\n", s.name);
        if replay_page(&o, &s.name, &sub)? {
            let _ = writeln!(figures, "[3-D attitude replay]({slug}/view.html)\n");
        }
        for f in files {
            if let Some(n) = f.file_name() {
                let n = n.to_string_lossy();
                let _ = writeln!(figures, "![{slug} {n}]({slug}/{n})");
            }
        }
    }
    md.push_str(OBSERVABILITY_NOTE);
    if !calib.is_empty() {
        md.push_str(
            "\nCalibration terms at the end of the run (largest error over the elements; \
             injected gyro gains +2 %, −3 %, +1.5 %, misalignments up to 0.008):\n\n\
             | experiment | gyro gain error | gyro misalignment error | accel misalignment error |\n\
             |---|---|---|---|\n",
        );
        md.push_str(&calib);
    }
    md.push_str(CONSISTENCY_HEADER);
    md.push_str(&consistency);
    md.push_str(&figures);
    Ok(md)
}

/// The consistency table's introduction and header ([`crate::consistency`]).
const CONSISTENCY_HEADER: &str = "\nConsistency over the scored ticks (`crate::consistency`): \
the NEES against the simulated truth (the attitude as its rotation-vector error, P mapped \
through the tangent-space Jacobian; n degrees of freedom), its mean, the single-tick \
95 % chi-square band and the share of ticks inside it (about 95 % when consistent; the \
ticks are correlated, so a mean is checked only by `estc montecarlo`); the NIS of each \
sensor per degree of freedom, its mean and the band of that mean (χ²(K)/K, K rows \
fused; 1 when consistent). The demo's tuning (`w` and `a` random walks of density 1) \
is far looser than the simulated motion: see the README, *Consistency*.\n\n\
| experiment | n | NEES mean [band], inside | attitude NEES (3) mean [band], inside | \
NIS per dof: mean [band] |\n|---|---|---|---|---|\n";

/// Appends `s`'s row of the consistency table to `md`.
fn consistency_row(md: &mut String, s: &Scenario, c: &Consistency) {
    use std::fmt::Write as _;
    let sum = c.summary(s.score_from);
    let show = |x: Option<crate::consistency::Stat>| x.map_or("—".into(), |x| x.show());
    let nis: Vec<String> = sum
        .nis
        .iter()
        .map(|(n, st)| format!("{n} {}", st.show()))
        .collect();
    let _ = writeln!(
        md,
        "| {} | {} | {} | {} | {} |",
        s.name,
        sum.dof,
        show(sum.nees),
        show(sum.attitude),
        nis.join("; ")
    );
}

/// Why tests 5 and 5b do not do what the report says, in `estc observe`'s terms
/// (`runtime/src/observe/tests.rs`, `docs/observability.md`).
const OBSERVABILITY_NOTE: &str =
    "\nTests 5 and 5b (accelerometer y, magnetometer x, y, the gyro off) \
do not reproduce the report: the box profile does not converge (no tuning tried does) and the \
spins do not diverge. `estc observe estimator-spec/specs/tracking.est --rows \
accel_y,mag_x,mag_y,gps_pos,gps_vel` finds the attitude locally observable in every 5 s window \
of both motions (marginal σ ≥ 13.8 times the prior's): the failure is not a rank loss but the \
nonlinear problem of three rows for three angles and three unknown rates. Without the GPS \
(`--rows accel_y,mag_x,mag_y`) a direction mixing the tilt with the horizontal acceleration \
(0.94 a_1 + 0.30 q_rot_d + 0.15 q_rot_n) is weak or unobservable in every window of the box \
profile.\n";

/// Writes `dir/view.html`, the run's 3-D attitude replay against the simulated truth;
/// `false` (nothing written) when the filter has no attitude quaternion.
fn replay_page(o: &Outcome, name: &str, dir: &std::path::Path) -> Result<bool, String> {
    let est = &o.result.estimates;
    if crate::view::find_quaternion(est).is_err() {
        return Ok(false);
    }
    let names = (name, Some("simulated"));
    crate::view::write_page(est, Some(&o.sim.truth), names, &dir.join("view.html"))?;
    Ok(true)
}

fn dedup(mut v: Vec<&str>) -> Vec<&str> {
    v.sort_unstable();
    v.dedup();
    v
}

/// The largest final error of the gyro gains (`s_g` diagonal), the gyro misalignments
/// (`s_g` off-diagonal) and the accelerometer misalignments (`l_a`, NaN without them),
/// for runs of a filter with `s_g`.
pub fn calibration_errors(o: &Outcome) -> Option<[f64; 3]> {
    let (e, t) = (&o.result.estimates, &o.sim.truth);
    let (last, tl) = (e.rows.last()?, t.rows.last()?);
    let err =
        |c: &str| -> Option<f64> { Some((last.get(e.column(c)?)? - tl.get(t.column(c)?)?).abs()) };
    let mut out = [0.0, 0.0, f64::NAN];
    for i in 0..9 {
        let v = err(&format!("s_g_{i}"))?;
        let k = usize::from(i % 4 != 0);
        out[k] = f64::max(out[k], v);
    }
    for i in 0..6 {
        if let Some(v) = err(&format!("l_a_{i}")) {
            out[2] = if out[2].is_nan() { v } else { out[2].max(v) };
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_report_lists_every_checked_experiment_once() {
        let all = report_scenarios().expect("scenarios");
        let slugs: Vec<&str> = all.iter().map(|(s, _)| *s).collect();
        assert_eq!(
            slugs,
            [
                "test1", "test2", "test3", "test4", "test5", "test5b", "test6", "test7", "test8",
                "test9", "test10", "test11", "test12", "test13", "calib34"
            ]
        );
        for (slug, s) in &all {
            assert!(by_name(s.filter).is_some(), "{slug}");
            let mut f = by_name(s.filter).expect("filter");
            assert!(s.config.apply(&mut *f).is_ok(), "{slug}");
        }
    }
}
