//! The commands that run the generated filters: `simulate`, `run`, `calibrate`, `plot`,
//! `view`, `observe`, `experiments`, `demo`; and bring real logs in and compare with them: `import ulog`,
//! `compare`.

use std::io::{BufWriter, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use estimator_runtime::atomic::{refuse_overwriting_inputs, replace, write_bytes};
use estimator_runtime::consistency::montecarlo::montecarlo;
use estimator_runtime::consistency::{Stat, Summary};
use estimator_runtime::experiments::{
    calibration_sensors, demo, run_builtin_checked, run_scenario_checked,
};
use estimator_runtime::filter::{estimate_columns_of, DynFilter};
use estimator_runtime::log::{
    read_log, read_table, write_log, write_table, write_table_header, write_table_row, BadRows,
    SensorLog,
};
use estimator_runtime::plot::{figure_files, plot_run, plot_run_checked, plottable};
use estimator_runtime::run::{run_into, Plan, RunConfig, RunResult};
use estimator_runtime::sim::{parse_profile, simulate, Sensors};
use estimator_runtime::spec::{load, Engine, Loaded, SpecError};
use estimator_runtime::text::sig;
use estimator_runtime::view::write_page;
use indicatif::{ProgressBar, ProgressStyle};

/// Prints `error: msg` (the one place that adds the prefix) and gives exit status 1.
fn fail(msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {msg}");
    ExitCode::from(1)
}

/// A spec that gives no built-in filter: its diagnostics as rendered, or the reason.
fn spec_failure(e: SpecError) -> ExitCode {
    eprint!("{}", e.0);
    ExitCode::from(1)
}

fn make_dir(dir: &Path) -> Result<(), ExitCode> {
    std::fs::create_dir_all(dir).map_err(|e| fail(format!("cannot create {}: {e}", dir.display())))
}

/// `estc simulate --profile P --seed N [--sensors S] [--imu-rate HZ] -o DIR`: writes
/// `DIR/log.csv` and `DIR/truth.csv`.
pub fn simulate_cmd(
    profile: &str,
    seed: u64,
    sensors: &str,
    imu_rate: f64,
    out: &Path,
) -> Result<(), ExitCode> {
    let motions = parse_profile(profile, seed).map_err(fail)?;
    let sensors = match sensors {
        "calibration" => calibration_sensors(),
        "disturbed" => Sensors::disturbed(),
        _ => Sensors::default(),
    };
    let sensors = sensors
        .at_imu_rate(imu_rate)
        .map_err(|e| fail(format!("--imu-rate: {e}")))?;
    let sim = simulate(&motions, &sensors, seed).map_err(fail)?;
    make_dir(out)?;
    let (log, truth) = (out.join("log.csv"), out.join("truth.csv"));
    write_log(&log, &sim.log).map_err(fail)?;
    write_table(&truth, &sim.truth).map_err(fail)?;
    let secs = sim.truth.t.last().copied().unwrap_or(0.0);
    say!(
        "{}: {} samples over {secs:.1} s ({}); {}: {} ticks",
        log.display(),
        sim.log.samples.len(),
        sim.log.sensors.join(", "),
        truth.display(),
        sim.truth.t.len()
    );
    Ok(())
}

fn progress_bar(total: u64) -> Option<ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = ProgressBar::new(total);
    if let Ok(style) = ProgressStyle::with_template("{bar:40} {pos}/{len} samples {elapsed}") {
        bar.set_style(style);
    }
    Some(bar)
}

/// The switches of `estc run`.
pub struct RunOptions {
    pub skip_bad_rows: bool,
    pub interpret: bool,
    /// Write every N-th estimate row (≥ 1).
    pub every: u64,
}

/// `estc run SPEC --log LOG [--config run.toml] [--every N] -o est.csv`.
pub fn run_cmd(
    spec: &Path,
    log: &Path,
    config: Option<&Path>,
    out: &Path,
    opts: RunOptions,
) -> Result<(), ExitCode> {
    let RunOptions {
        skip_bad_rows,
        interpret,
        every,
    } = opts;
    let mut inputs = vec![("the log", log), ("the spec", spec)];
    inputs.extend(config.map(|c| ("the run config", c)));
    refuse_overwriting_inputs(out, &inputs).map_err(fail)?;
    let prefer = if interpret {
        Engine::Interpreted
    } else {
        Engine::Compiled
    };
    let Loaded {
        mut filter,
        engine,
        info,
    } = load(spec, prefer).map_err(spec_failure)?;
    let cfg = match config {
        Some(c) => RunConfig::load(c).map_err(fail)?,
        None => RunConfig::default(),
    };
    let plan = cfg
        .apply_with(&mut *filter, &info)
        .map_err(|e| fail(config.map_or_else(|| e.to_string(), |c| e.in_file(c))))?;
    let bad = if skip_bad_rows {
        BadRows::Skip
    } else {
        BadRows::Fail
    };
    let (log_data, skipped) = read_log(log, bad).map_err(fail)?;
    if skipped > 0 {
        eprintln!(
            "warning: {}: skipped {skipped} malformed rows",
            log.display()
        );
    }
    let started = Instant::now();
    let bar = progress_bar(log_data.samples.len() as u64);
    let target = Output { log, out, every };
    let result = run_to_file(&mut *filter, &log_data, &plan, &target, &mut |done, _| {
        if let Some(b) = &bar {
            b.set_position(done as u64);
        }
    });
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let result = result.map_err(fail)?;
    eprint!("{result}");
    let rows = result.ticks.div_ceil(every.max(1));
    eprintln!(
        "{}: {} ticks of `{}` ({}), {rows} rows written, in {:.3} s (run and write)",
        out.display(),
        result.ticks,
        filter.name(),
        match engine {
            Engine::Compiled => "compiled",
            Engine::Interpreted => "interpreted",
        },
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Where a run's estimates go: the estimate file `out`, one row in `every`; the log
/// names errors.
struct Output<'a> {
    log: &'a Path,
    out: &'a Path,
    every: u64,
}

/// Runs the filter, streaming each tick's estimate (every `every`-th) into a temporary
/// file that becomes `out` only when the whole run succeeded (memory does not grow with
/// the ticks; a run that stops leaves no estimate file, or the previous one).
fn run_to_file(
    filter: &mut dyn DynFilter,
    log_data: &SensorLog,
    plan: &Plan,
    target: &Output<'_>,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<RunResult, String> {
    let Output { log, out, every } = *target;
    let columns = estimate_columns_of(&*filter);
    replace(out, |_, file| {
        let mut w = BufWriter::new(file);
        let mut failed: Option<String> = None;
        let io = |e: &dyn std::fmt::Display| format!("{}: cannot write: {e}", out.display());
        write_table_header(&mut w, &columns).map_err(|e| io(&e))?;
        let mut tick = 0u64;
        let r = run_into(filter, log_data, plan, progress, &mut |t, row| {
            let due = tick.checked_rem(every) == Some(0);
            tick += 1;
            if !due {
                return Ok(());
            }
            write_table_row(&mut w, t, row).inspect_err(|e| failed = Some(e.to_string()))
        });
        if let Some(e) = failed {
            return Err(io(&e));
        }
        let r = r.map_err(|e| e.in_file(log).to_string())?;
        w.flush().map_err(|e| io(&e))?;
        Ok(r)
    })
}

/// `estc demo [--seed N] [-o DIR]`.
pub fn demo_cmd(seed: u64, out: &Path, spec: Option<&Path>) -> Result<(), ExitCode> {
    let started = Instant::now();
    let mut scenario = demo(seed);
    let (o, checks) = match spec {
        Some(file) => {
            let l = load(file, Engine::Compiled).map_err(spec_failure)?;
            scenario.name = format!("demo: box profile, `{}`, all sensors", l.filter.name());
            run_scenario_checked(&scenario, l.filter, &l.info).map_err(fail)?
        }
        None => run_builtin_checked(&scenario).map_err(fail)?,
    };
    make_dir(out)?;
    let files: [(PathBuf, &estimator_runtime::log::Table); 2] = [
        (out.join("truth.csv"), &o.sim.truth),
        (out.join("estimate.csv"), &o.result.estimates),
    ];
    write_log(&out.join("log.csv"), &o.sim.log).map_err(fail)?;
    for (p, t) in &files {
        write_table(p, t).map_err(fail)?;
    }
    let s = &o.score;
    let secs = o.sim.truth.t.last().copied().unwrap_or(0.0);
    say!(
        "{} (seed {seed}): {secs:.0} s simulated, {} IMU ticks",
        scenario.name,
        o.result.ticks
    );
    put!("{}", o.result);
    say!(
        "attitude error after {:.0} s: RMS {:.3}°, max {:.3}°",
        scenario.score_from,
        s.attitude_rms_deg,
        s.attitude_max_deg
    );
    say!(
        "gyro bias error at the end [°/s]: {:+.4} {:+.4} {:+.4}",
        s.bias_error[0].to_degrees(),
        s.bias_error[1].to_degrees(),
        s.bias_error[2].to_degrees()
    );
    say!(
        "rate error RMS [°/s]: {:.3} {:.3} {:.3}",
        s.rate_rms[0].to_degrees(),
        s.rate_rms[1].to_degrees(),
        s.rate_rms[2].to_degrees()
    );
    print_consistency(&checks.summary(scenario.score_from), scenario.score_from);
    let figures = plot_run_checked(&o.result.estimates, Some(&o.sim.truth), Some(&checks), out)
        .map_err(fail)?;
    let mut figures: Vec<String> = figures
        .iter()
        .filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect();
    let names = ("estimate.csv", Some("truth.csv"));
    write_page(
        &o.result.estimates,
        Some(&o.sim.truth),
        names,
        &out.join("view.html"),
    )
    .map_err(fail)?;
    figures.push("view.html".into());
    say!(
        "files in {}: log.csv, truth.csv, estimate.csv, {} ({:.2} s)",
        out.display(),
        figures.join(", "),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// The NEES and NIS lines of `estc demo`.
fn print_consistency(s: &Summary, from: f64) {
    let show = |x: Option<Stat>| x.map_or("—".to_owned(), |x| x.show());
    say!(
        "NEES after {from:.0} s ({} dof): mean [95 % band of one tick], ticks inside: {}; \
         attitude (3 dof): {}",
        s.dof,
        show(s.nees),
        show(s.attitude)
    );
    let nis: Vec<String> = s
        .nis
        .iter()
        .map(|(n, st)| format!("{n} {}", st.show()))
        .collect();
    say!("NIS per dof, mean [95 % band]: {}", nis.join("; "));
}

/// `estc montecarlo`: `runs` seeds from `seed` of the demo or of experiment `slug`, its
/// run config replaced by `config`'s when given; `DIR/montecarlo.md` and `DIR/nees.png`.
pub fn montecarlo_cmd(
    (runs, seed): (u64, u64),
    slug: Option<&str>,
    config: Option<&Path>,
    out: &Path,
) -> Result<(), ExitCode> {
    let started = Instant::now();
    let mut scenario = match slug {
        None => demo(seed),
        Some(slug) => {
            let all = estimator_runtime::experiments::report_scenarios().map_err(fail)?;
            let known: Vec<&str> = all.iter().map(|(s, _)| *s).collect();
            let list = known.join(", ");
            all.into_iter()
                .find(|(s, _)| *s == slug)
                .map(|(_, s)| s)
                .ok_or_else(|| fail(format!("no experiment `{slug}`: expected one of {list}")))?
        }
    };
    if runs == 0 {
        return Err(fail("--runs must be at least 1"));
    }
    if let Some(c) = config {
        scenario.config = RunConfig::load(c).map_err(fail)?;
    }
    let seeds: Vec<u64> = (0..runs).map(|k| seed.wrapping_add(k)).collect();
    let mc = montecarlo(&scenario, &seeds, None).map_err(fail)?;
    make_dir(out)?;
    let md = mc.report(&scenario.name);
    write_bytes(&out.join("montecarlo.md"), md.as_bytes()).map_err(fail)?;
    let file = out.join("nees.png");
    estimator_runtime::plot_error::write_montecarlo(&mc, &file).map_err(fail)?;
    put!("{md}");
    say!(
        "files in {}: montecarlo.md, nees.png ({:.1} s, {} threads)",
        out.display(),
        started.elapsed().as_secs_f64(),
        estimator_runtime::consistency::montecarlo::threads()
    );
    Ok(())
}

/// `[a, b, c]` to `digits` significant digits.
fn vec3(v: &[f64], digits: usize) -> String {
    let parts: Vec<String> = v.iter().map(|x| sig(*x, digits)).collect();
    format!("[{}]", parts.join(", "))
}

/// The coverage line of a sphere fit, and a warning on stderr when it is too small.
fn coverage(spread: f64) {
    use estimator_runtime::calib::MIN_SPREAD;
    say!(
        "direction spread: {} (readings all round the sphere: 0.577, a hemisphere: 0.289)",
        sig(spread, 3)
    );
    if spread < MIN_SPREAD {
        eprintln!(
            "warning: the readings cover too little of the sphere for a trustworthy fit \
             (direction spread {} < {MIN_SPREAD}): the centre and the radius trade against \
             each other and the standard errors understate it; rotate the sensor through \
             all orientations while logging",
            sig(spread, 3)
        );
    }
}

/// `estc calibrate mag|accel LOG [--g0 G]`: the sphere fit of one sensor's readings,
/// values to 6 significant digits and standard errors to 2 whatever the unit.
pub fn calibrate_cmd(sensor: &str, log: &Path, g0: f64) -> Result<(), ExitCode> {
    use estimator_runtime::calib::{dip_angle, fit_accel, fit_mag, readings};
    let (data, _) = read_log(log, BadRows::Fail).map_err(fail)?;
    let name = match sensor {
        "mag" | "accel" => sensor,
        other => return Err(fail(format!("unknown sensor `{other}` (mag or accel)"))),
    };
    let r = readings(&data, name);
    if name == "mag" {
        let f =
            fit_mag(&r).map_err(|e| fail(format!("{}: `mag` sphere fit: {e}", log.display())))?;
        say!("magnetometer sphere fit of {} readings:", f.samples);
        say!(
            "centre (bias): {} ± {}",
            vec3(&f.centre, 6),
            vec3(&f.centre_se, 2)
        );
        say!(
            "radius (field norm): {} ± {}",
            sig(f.radius, 6),
            sig(f.radius_se, 2)
        );
        say!("residual RMS: {}", sig(f.rms, 3));
        coverage(f.spread);
        // The dip needs the accelerometer too; report it when the log has both.
        if let Ok(acc) = fit_accel(&readings(&data, "accel"), g0) {
            if let Ok((dip, n)) = dip_angle(&data, &acc, f.centre, 0.02) {
                say!(
                    "dip angle: {:.3}° below the horizon ({:.3}° from the vertical; {n} pairs)",
                    dip.to_degrees(),
                    90.0 - dip.to_degrees()
                );
            }
        }
    } else {
        let f = fit_accel(&r, g0)
            .map_err(|e| fail(format!("{}: `accel` sphere fit: {e}", log.display())))?;
        say!(
            "accelerometer sphere fit of {} readings (g0 = {g0}):",
            f.samples
        );
        say!("gains K: {} ± {}", vec3(&f.gain, 6), vec3(&f.gain_se, 2));
        say!("bias beta: {} ± {}", vec3(&f.bias, 6), vec3(&f.bias_se, 2));
        say!("residual RMS: {} m/s²", sig(f.rms, 3));
        coverage(f.spread);
        say!("# run.toml for the tracking filters:\n[params]");
        say!("S_a = {}", vec3(&f.s_a(), 6));
        say!("beta_a = {}", vec3(&f.bias, 6));
    }
    Ok(())
}

/// `estc plot est.csv [--truth truth.csv] -o DIR`.
pub fn plot_cmd(estimate: &Path, truth: Option<&Path>, out: &Path) -> Result<(), ExitCode> {
    let est = read_table(estimate).map_err(fail)?;
    plottable(&est).map_err(|e| fail(format!("{}: {e}", estimate.display())))?;
    let mut inputs = vec![("the estimate", estimate)];
    inputs.extend(truth.map(|t| ("the truth", t)));
    for figure in figure_files(&est, out) {
        refuse_overwriting_inputs(&figure, &inputs).map_err(fail)?;
    }
    let truth = truth.map(read_table).transpose().map_err(fail)?;
    for f in plot_run(&est, truth.as_ref(), out).map_err(fail)? {
        say!("{}", f.display());
    }
    Ok(())
}

/// `estc view EST [--truth TRUTH] -o view.html`: the attitude replay page.
pub fn view_cmd(estimate: &Path, truth: Option<&Path>, out: &Path) -> Result<(), ExitCode> {
    let summary = estimator_runtime::view::write_view(estimate, truth, out).map_err(fail)?;
    say!("{}: {summary}", out.display());
    Ok(())
}

/// `estc observe SPEC [--rows LIST] [--log LOG | --profile P]`: the analysis printed.
pub fn observe_cmd(
    spec: &Path,
    source: &estimator_runtime::observe::source::Source,
    options: &estimator_runtime::observe::Options,
) -> Result<(), ExitCode> {
    use estimator_runtime::observe::{analyse, source::trajectory, text::render};
    let spec =
        estimator_spec::load_file(spec).map_err(|d| spec_failure(SpecError(d.render(false))))?;
    let (traj, log) = trajectory(&spec, source).map_err(fail)?;
    let analysis = analyse(&spec, &traj, &log, options).map_err(fail)?;
    put!("{}", render(&analysis));
    Ok(())
}

/// `estc experiments -o DIR`: `DIR/report.md` and the figures.
pub fn experiments_cmd(out: &Path, spec: Option<&Path>) -> Result<(), ExitCode> {
    let started = Instant::now();
    let user = match spec {
        Some(file) => Some(
            estimator_spec::load_file(file)
                .map_err(|d| spec_failure(SpecError(d.render(false))))?,
        ),
        None => None,
    };
    make_dir(out)?;
    let md = estimator_runtime::experiments::report(out, user.as_ref()).map_err(fail)?;
    let file = out.join("report.md");
    write_bytes(&file, md.as_bytes()).map_err(fail)?;
    say!(
        "{} ({:.1} s)",
        file.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// `estc import ulog FILE -o DIR [--partial]`.
pub fn import_ulog_cmd(file: &Path, out: &Path, partial: bool) -> Result<(), ExitCode> {
    use estimator_runtime::ulog;
    let started = Instant::now();
    let imported = ulog::import(file, partial).map_err(fail)?;
    let written = ulog::write(&imported, out, file).map_err(fail)?;
    put!("{}: {}", file.display(), imported.summary);
    match &imported.field {
        Some(f) => put!("{f}"),
        None => say!("no field direction (no magnetometer): keep the spec's m_ned"),
    }
    let names: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
    say!(
        "wrote {} ({:.2} s)",
        names.join(", "),
        started.elapsed().as_secs_f64()
    );
    let d = out.display();
    say!(
        "next: estc run estimator-spec/specs/tracking.est --log {d}/log.csv --config \
         {d}/run.toml -o {d}/est.csv"
    );
    if imported.summary.origin.is_none() {
        say!(
            "  or, without GPS, the AHRS: estc run estimator-spec/specs/ahrs.est --log \
             {d}/log.csv --config {d}/ahrs.toml -o {d}/est.csv"
        );
    }
    if imported.reference.is_some() {
        say!("      estc compare {d}/est.csv {d}/reference.csv --plot {d}/compare.png");
    }
    Ok(())
}

/// `estc compare EST REF [--from S] [--to S] [--plot PNG]`.
pub fn compare_cmd(
    estimate: &Path,
    reference: &Path,
    from: Option<f64>,
    to: Option<f64>,
    plot: Option<&Path>,
) -> Result<(), ExitCode> {
    use estimator_runtime::compare::{compare, plot_errors, Window};
    let window = Window::new(from, to).map_err(fail)?;
    if let Some(p) = plot {
        refuse_overwriting_inputs(
            p,
            &[("the estimate", estimate), ("the reference", reference)],
        )
        .map_err(fail)?;
    }
    let est = read_table(estimate).map_err(fail)?;
    let reference_table = read_table(reference).map_err(fail)?;
    let c = compare(&est, &reference_table, &window).map_err(fail)?;
    put!("{c}");
    if let Some(p) = plot {
        plot_errors(&c, p).map_err(fail)?;
        say!("{}", p.display());
    }
    Ok(())
}
