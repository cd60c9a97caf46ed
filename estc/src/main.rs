//! `estc`: the estimator compiler's command line.
//!
//! - `estc check FILE`: validate a spec, print every diagnostic; exit 0 if valid, 1 if not.
//! - `estc jacobian FILE`: print F and every measurement's H, block by block.
//! - `estc gen FILE [--precision f32|f64] [--rank-one unrolled|looped|auto] [--fix P,…]
//!   [--predict …] [-o OUT [--check]]`: print or write the generated Rust module; with
//!   `--check`, exit 1 with a short summary when OUT is not what it would write now. With `--lang c -o DIR`, write
//!   the C99 header and source (`DIR/<name>.h`, `DIR/<name>.c`; `--check` checks both).
//! - `estc ops FILE`: op counts of every generated function next to the dense formulation.
//! - `estc simulate --profile box --seed N -o DIR`: artificial sensor log and truth.
//! - `estc run SPEC --log LOG [--config run.toml] [--every N] -o est.csv`: a filter on a log.
//! - `estc import ulog FILE.ulg -o DIR`: a PX4 log to DIR/log.csv, reference.csv, run.toml.
//! - `estc compare EST REF [--from S] [--to S] [--plot PNG]`: attitude and position errors.
//! - `estc view EST [--truth TRUTH] -o view.html`: a self-contained HTML page replaying
//!   the attitude history on a 3-D airframe.
//! - `estc observe SPEC [--rows LIST] [--log LOG | --profile P]`: local observability of
//!   the chosen rows along a trajectory (rank, unobservable and weak directions by name).
//! - `estc demo`: simulate the box profile, run the tracking filter, print the errors.
//! - `estc new DIR [--firmware] [--path REPO]`: a project of your own around a filter
//!   (host binary or Cortex-M4F firmware), built with the build API.

#[macro_use]
mod out;

mod gen_c;
mod new;
mod runtime_cmds;

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use codegen::emit::{GenError, GenOptions};
use codegen::lower::program::{self, RankOneStyle};
use codegen::lower::{LowerOptions, LoweredFilter, PredictStrategy};
use estimator_spec::model::{Estimator, Precision};

#[derive(Parser)]
#[command(
    name = "estc",
    version,
    about = "The estimator compiler: Kalman-filter specs to scalar-update Rust"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum PrecisionArg {
    F32,
    F64,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum LangArg {
    Rust,
    C,
}

#[derive(Clone, Copy, ValueEnum)]
enum RankOneArg {
    Unrolled,
    Looped,
    Auto,
}

#[derive(Clone, Copy, ValueEnum)]
enum PredictArg {
    Cheapest,
    Chained,
    Staged,
    Expanded,
}

impl PrecisionArg {
    fn precision(self) -> Precision {
        match self {
            PrecisionArg::F32 => Precision::F32,
            PrecisionArg::F64 => Precision::F64,
        }
    }
}

impl RankOneArg {
    fn style(self) -> RankOneStyle {
        match self {
            RankOneArg::Unrolled => RankOneStyle::Unrolled,
            RankOneArg::Looped => RankOneStyle::Looped,
            RankOneArg::Auto => RankOneStyle::DEFAULT,
        }
    }
}

impl PredictArg {
    fn strategy(self) -> PredictStrategy {
        match self {
            PredictArg::Cheapest => PredictStrategy::Cheapest,
            PredictArg::Chained => PredictStrategy::Chained,
            PredictArg::Staged => PredictStrategy::Staged,
            PredictArg::Expanded => PredictStrategy::Expanded,
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// Parse and validate a spec; print all diagnostics (exit 1 if any).
    Check { file: PathBuf },
    /// Print the process Jacobian F and every measurement Jacobian H, block by block.
    Jacobian { file: PathBuf },
    /// Generate the Rust module of a spec.
    Gen {
        file: PathBuf,
        /// Override the spec's scalar precision.
        #[arg(long, value_enum)]
        precision: Option<PrecisionArg>,
        /// Write to this file instead of standard output (`--lang c`: to this directory,
        /// `DIR/<name>.h` and `DIR/<name>.c`).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// The language of the generated code: a Rust module, or a C99 header and source.
        #[arg(long, value_enum, default_value = "rust")]
        lang: LangArg,
        /// The rank-one covariance correction: straight-line code, one shared loop
        /// (smaller flash), or unrolled up to 256 touched entries.
        #[arg(long, value_enum, default_value = "auto")]
        rank_one: RankOneArg,
        /// Parameters to fix at their defaults at generation time (comma-separated).
        #[arg(long, value_delimiter = ',')]
        fix: Vec<String>,
        /// How predict computes F P Fᵀ: the cheapest of the strategies, or one of them.
        #[arg(long, value_enum, default_value = "cheapest")]
        predict: PredictArg,
        /// Write nothing: exit 1 with a short summary of the differences when OUT is not
        /// what the spec generates now (a committed module gone stale), 0 when it is.
        #[arg(long, requires = "output")]
        check: bool,
    },
    /// Op counts per generated function, against the dense formulation.
    Ops {
        file: PathBuf,
        /// Parameters to fix at their defaults at generation time (comma-separated).
        #[arg(long, value_delimiter = ',')]
        fix: Vec<String>,
        /// How predict computes F P Fᵀ: the cheapest of the strategies, or one of them.
        #[arg(long, value_enum, default_value = "cheapest")]
        predict: PredictArg,
        /// Also break every function down by step.
        #[arg(long)]
        steps: bool,
    },
    /// Simulate a motion profile: writes DIR/log.csv (t,sensor,x,y,z) and DIR/truth.csv.
    Simulate {
        /// Segments joined by `+`: rest[:SECONDS], box[:REPEATS], flight[:SECONDS],
        /// spin[:x|y|z].
        #[arg(long, default_value = "box")]
        profile: String,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// `ideal` (calibrated accelerometer and magnetometer, gyro bias only),
        /// `calibration` (injected gyro and accelerometer gains, misalignments, biases) or
        /// `disturbed` (ideal, and a magnetic disturbance of half the Earth's field, east
        /// and up, from 30 s to 60 s).
        #[arg(long, default_value = "ideal", value_parser = ["ideal", "calibration", "disturbed"])]
        sensors: String,
        /// Gyro and accelerometer rate [Hz]: 1000 divided by a whole number (the same
        /// noise density as at the default 25 Hz: more noise per sample).
        #[arg(long, default_value_t = 25.0, value_name = "HZ")]
        imu_rate: f64,
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Run SPEC's filter on a sensor log (interpreted; a shipped spec compiled in a build with the `compiled` feature); writes the estimate CSV.
    Run {
        spec: PathBuf,
        #[arg(long)]
        log: PathBuf,
        /// TOML overrides: params, init, init_var, disable, inhibit, gate, bound, schedule,
        /// delay, feed, align (the initial attitude from the first samples), tick, timing,
        /// max_gap, imu, imu_period, imu_sensors
        /// (checked; errors as file:line:column: key).
        #[arg(long)]
        config: Option<PathBuf>,
        #[arg(short, long)]
        output: PathBuf,
        /// Skip (and count) malformed log rows instead of stopping at the first.
        #[arg(long)]
        skip_bad_rows: bool,
        /// Run the spec through the IR interpreter even when it is a built-in one compiled
        /// into this build (any other spec always is; the results are the same bits).
        #[arg(long)]
        interpret: bool,
        /// Write every N-th estimate row (the first tick's, then one in N): an hour at
        /// 250 Hz is 0.9 million rows otherwise. The filter still runs at every tick.
        #[arg(long, default_value_t = 1, value_name = "N",
              value_parser = clap::value_parser!(u64).range(1..))]
        every: u64,
    },
    /// Convert a flight log into estc's files: DIR/log.csv (the sensors), DIR/reference.csv
    /// (the log's onboard attitude and position) and DIR/run.toml (the field direction).
    Import {
        #[command(subcommand)]
        format: ImportFormat,
    },
    /// Compare an estimate with a reference (e.g. an import's reference.csv): attitude
    /// error in roll, pitch and yaw, position error, RMS and max; a PNG with --plot.
    Compare {
        estimate: PathBuf,
        reference: PathBuf,
        /// Compare from this time on [s].
        #[arg(long)]
        from: Option<f64>,
        /// Compare up to this time [s].
        #[arg(long)]
        to: Option<f64>,
        /// Write the errors over time as this PNG.
        #[arg(long)]
        plot: Option<PathBuf>,
    },
    /// Sphere-fit calibration of a log's magnetometer (centre, radius, dip angle) or
    /// accelerometer (diagonal gains, bias) readings.
    Calibrate {
        #[arg(value_parser = ["mag", "accel"])]
        sensor: String,
        log: PathBuf,
        /// Gravity [m/s²] for the accelerometer fit.
        #[arg(long, default_value_t = 9.81)]
        g0: f64,
    },
    /// PNG figures of an estimate CSV: against the truth if given, the attitude error in
    /// degrees (roll, pitch, yaw, angle), the rate and gyro-drift errors in °/s with ±3σ
    /// from the variances; else roll, pitch, yaw, rates and drifts as estimated; log10
    /// variances; gains and misalignments for calibration filters. (The attitude's ±3σ
    /// needs P's off-diagonal terms: `estc demo` and `estc experiments` draw it.)
    Plot {
        estimate: PathBuf,
        #[arg(long)]
        truth: Option<PathBuf>,
        #[arg(short, long)]
        output: PathBuf,
    },
    /// A self-contained HTML page replaying the attitude history of an estimate CSV on a
    /// 3-D airframe (the truth as a ghost if given): play/pause, time slider, speed, the
    /// roll/pitch/yaw and the attitude standard deviations (of the quaternion's components,
    /// or, for an error-state filter, of its rotation error δθ, in degrees).
    View {
        /// The estimate CSV (`estc run`, `estc demo`): `t`, the state (with a quaternion
        /// block, `q_0..q_3`), `var_…` (an error-state filter: `var_dtheta_q_0..2`).
        estimate: PathBuf,
        /// The truth CSV (`estc simulate`), drawn as a translucent ghost.
        #[arg(long)]
        truth: Option<PathBuf>,
        /// The HTML page to write (never one of the inputs).
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Local observability of the chosen measurement rows along a trajectory: the rank,
    /// the unobservable directions by state name, the weakly observable ones with their
    /// singular values, whole and per window (method: docs/observability.md).
    Observe {
        /// The spec (`.est`).
        spec: PathBuf,
        /// The rows to analyse, comma-separated: row names (`accel_y`, `mag_x`) or whole
        /// measurements (`gyro`); default every row.
        #[arg(long, value_delimiter = ',')]
        rows: Vec<String>,
        /// A sensor log to run the spec on: its estimate is the trajectory.
        #[arg(long, conflicts_with = "profile")]
        log: Option<PathBuf>,
        /// A motion profile to simulate (`estc simulate`'s): its truth is the trajectory.
        #[arg(long, default_value = "box:1")]
        profile: String,
        /// The simulation's seed (with --profile).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Window length [s].
        #[arg(long, default_value_t = 5.0)]
        window: f64,
        /// Singular values at or below this are reported as weak (1: the window knows
        /// the direction no better than the prior, init_var).
        #[arg(long, default_value_t = 1.0)]
        weak: f64,
    },
    /// Run the report's experiments (tests 1-13, 5b): DIR/report.md with a table of
    /// the results, a consistency table (NEES, NIS per sensor, against their chi-square
    /// bands) and the figures of each.
    Experiments {
        #[arg(short, long, default_value = "estc-experiments")]
        output: PathBuf,
        /// A spec of your own in place of the built-in filter of the same estimator name
        /// (only that filter's experiments run).
        #[arg(long)]
        spec: Option<PathBuf>,
    },
    /// Monte Carlo consistency: the demo (or one experiment) over RUNS seeds, in parallel
    /// on every core (rayon; `RAYON_NUM_THREADS` sets the threads); the NEES averaged over
    /// the runs at each tick against its band χ²(RUNS·n)/RUNS, the NIS per sensor pooled
    /// over the runs; writes DIR/montecarlo.md and DIR/nees.png. The same bits whatever
    /// the number of threads.
    Montecarlo {
        #[arg(long, default_value_t = 20)]
        runs: u64,
        /// The first seed (the runs take SEED, SEED+1, …).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// An experiment of `estc experiments` (test1, test2, …, test11) instead of the
        /// demo's scenario.
        #[arg(long)]
        experiment: Option<String>,
        /// A run config (`estc run --config`'s TOML) in place of the scenario's, e.g. a
        /// tuning to check (`[params]` q_w = 1e-3, q_a = 0.1: the simulator's motion).
        #[arg(long)]
        config: Option<PathBuf>,
        #[arg(short, long, default_value = "estc-montecarlo")]
        output: PathBuf,
    },
    /// Simulate the box profile, run the tracking filter, print its errors.
    Demo {
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(short, long, default_value = "estc-demo")]
        output: PathBuf,
        /// Run this spec instead of the built-in tracking filter (compiled when it is a
        /// shipped spec, interpreted otherwise); it must fuse the tracking sensors.
        #[arg(long)]
        spec: Option<PathBuf>,
    },
    /// Create a project of your own in DIR: a filter spec, the build.rs that compiles it,
    /// and a program that runs it on a simulated body (host, or Cortex-M4F firmware).
    New {
        /// The project's directory; its last component names the crate and the filter.
        dir: PathBuf,
        /// A `no_std` Cortex-M4F firmware run under QEMU instead of a host program.
        #[arg(long)]
        firmware: bool,
        /// The estimator compiler's repository, which `estimator-core` and `estc-build`
        /// come from (default: where this estc was built); relative to DIR.
        #[arg(long, value_name = "REPO")]
        path: Option<PathBuf>,
    },
}

#[derive(Subcommand)]
enum ImportFormat {
    /// A PX4 ULog file (.ulg): IMU, magnetometer, GPS (to NED about the first fix), the
    /// onboard attitude and local position.
    Ulog {
        file: PathBuf,
        /// The directory to write log.csv, reference.csv and run.toml into.
        #[arg(short, long)]
        output: PathBuf,
        /// Import a truncated or partly corrupt log up to where it breaks.
        #[arg(long)]
        partial: bool,
    },
}

fn load(file: &Path) -> Result<Estimator, ExitCode> {
    match estimator_spec::load_file(file) {
        Ok(spec) => Ok(spec),
        Err(diags) => {
            eprint!("{}", diags.render(std::io::stderr().is_terminal()));
            Err(ExitCode::from(1))
        }
    }
}

fn lower(
    spec: &Estimator,
    fixed_params: Vec<String>,
    predict: PredictArg,
) -> Result<LoweredFilter, ExitCode> {
    let opts = LowerOptions {
        fixed_params,
        predict: predict.strategy(),
    };
    LoweredFilter::with_options(spec, &opts).map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(1)
    })
}

/// A generation that failed: an option that does not fit the spec exits 1, output the
/// printer refuses 2.
fn gen_failed(file: &Path, e: GenError) -> ExitCode {
    let code = match e {
        GenError::Options(_) => 1,
        GenError::Emit(_) => 2,
    };
    eprintln!("error: {}: {e}", file.display());
    ExitCode::from(code)
}

/// `gen`'s module text.
fn generate(spec: &Estimator, file: &Path, options: &GenOptions) -> Result<String, ExitCode> {
    let source_name = codegen::emit::source_name(file);
    codegen::emit::generate(spec, &source_name, options).map_err(|e| gen_failed(file, e))
}

/// `gen --lang c`'s two files.
fn generate_c(
    spec: &Estimator,
    file: &Path,
    options: &GenOptions,
) -> Result<codegen::emit::CFiles, ExitCode> {
    let source_name = codegen::emit::source_name(file);
    codegen::emit::generate_c(spec, &source_name, options).map_err(|e| gen_failed(file, e))
}

/// `gen --check`: exit 1 with the summary when `path` is not `text`, writing nothing.
fn check_output(path: &Path, text: &str) -> Result<(), ExitCode> {
    codegen::emit::check_file(path, text).map_err(|summary| {
        eprintln!("error: {summary}");
        ExitCode::from(1)
    })
}

/// Writes `gen`'s output to `path` whole or not at all, never over the spec it came from.
fn write_output(path: &Path, spec: &Path, text: &str) -> Result<(), ExitCode> {
    use estimator_runtime::atomic::{refuse_overwriting_inputs, write_bytes};
    refuse_overwriting_inputs(path, &[("the spec", spec)])
        .and_then(|()| write_bytes(path, text.as_bytes()).map_err(|e| e.to_string()))
        .map_err(|e| {
            eprintln!("error: {e}");
            ExitCode::from(2)
        })
}

fn run(cli: Cli) -> Result<(), ExitCode> {
    match cli.command {
        Command::Check { file } => {
            let spec = load(&file)?;
            say!(
                "{}: ok — estimator `{}`, {} states, {} measurement rows",
                file.display(),
                spec.name,
                spec.state_len(),
                spec.row_count()
            );
        }
        Command::Jacobian { file } => {
            let spec = load(&file)?;
            put!("{}", codegen::report::jacobian_text(&spec));
        }
        Command::Gen {
            file,
            precision,
            output,
            lang,
            rank_one,
            fix,
            predict,
            check,
        } => {
            let spec = load(&file)?;
            let options = GenOptions {
                precision: precision.map(PrecisionArg::precision),
                rank_one: rank_one.style(),
                lower: LowerOptions {
                    fixed_params: fix,
                    predict: predict.strategy(),
                },
            };
            if lang == LangArg::C {
                let files = generate_c(&spec, &file, &options)?;
                return gen_c::write(&file, &files, output.as_deref(), check);
            }
            let text = generate(&spec, &file, &options)?;
            match output {
                Some(path) if check => check_output(&path, &text)?,
                Some(path) => write_output(&path, &file, &text)?,
                None => put!("{text}"),
            }
        }
        Command::Ops {
            file,
            steps,
            fix,
            predict,
        } => {
            let spec = load(&file)?;
            let lowered = lower(&spec, fix, predict)?;
            let ir = program::build(&lowered, RankOneStyle::DEFAULT);
            put!("{}", codegen::report::ops_text(&lowered, &ir));
            if steps {
                put!("{}", codegen::report::steps_text(&lowered, &ir));
            }
        }
        Command::Simulate {
            profile,
            seed,
            sensors,
            imu_rate,
            output,
        } => runtime_cmds::simulate_cmd(&profile, seed, &sensors, imu_rate, &output)?,
        Command::Run {
            spec,
            log,
            config,
            output,
            skip_bad_rows,
            interpret,
            every,
        } => runtime_cmds::run_cmd(
            &spec,
            &log,
            config.as_deref(),
            &output,
            runtime_cmds::RunOptions {
                skip_bad_rows,
                interpret,
                every,
            },
        )?,
        Command::Import {
            format:
                ImportFormat::Ulog {
                    file,
                    output,
                    partial,
                },
        } => runtime_cmds::import_ulog_cmd(&file, &output, partial)?,
        Command::Compare {
            estimate,
            reference,
            from,
            to,
            plot,
        } => runtime_cmds::compare_cmd(&estimate, &reference, from, to, plot.as_deref())?,
        Command::Calibrate { sensor, log, g0 } => runtime_cmds::calibrate_cmd(&sensor, &log, g0)?,
        Command::Plot {
            estimate,
            truth,
            output,
        } => runtime_cmds::plot_cmd(&estimate, truth.as_deref(), &output)?,
        Command::View {
            estimate,
            truth,
            output,
        } => runtime_cmds::view_cmd(&estimate, truth.as_deref(), &output)?,
        Command::Observe {
            spec,
            rows,
            log,
            profile,
            seed,
            window,
            weak,
        } => {
            let options = estimator_runtime::observe::Options { rows, window, weak };
            let source = match &log {
                Some(file) => estimator_runtime::observe::source::Source::Log(file),
                None => estimator_runtime::observe::source::Source::Profile(&profile, seed),
            };
            runtime_cmds::observe_cmd(&spec, &source, &options)?
        }
        Command::Experiments { output, spec } => {
            runtime_cmds::experiments_cmd(&output, spec.as_deref())?;
        }
        Command::Montecarlo {
            runs,
            seed,
            experiment,
            config,
            output,
        } => runtime_cmds::montecarlo_cmd(
            (runs, seed),
            experiment.as_deref(),
            config.as_deref(),
            &output,
        )?,
        Command::Demo { seed, output, spec } => {
            runtime_cmds::demo_cmd(seed, &output, spec.as_deref())?;
        }
        Command::New {
            dir,
            firmware,
            path,
        } => new_cmd(&dir, firmware, path.as_deref())?,
    }
    Ok(())
}

fn new_cmd(dir: &Path, firmware: bool, repo: Option<&Path>) -> Result<(), ExitCode> {
    let kind = if firmware {
        new::Kind::Firmware
    } else {
        new::Kind::Host
    };
    let names = new::create(dir, kind, repo).map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(1)
    })?;
    let (what, run) = match kind {
        new::Kind::Host => ("host program", "cargo run"),
        new::Kind::Firmware => ("Cortex-M4F firmware", "cargo run --release"),
    };
    say!(
        "Created `{}` ({what}) in {}: filter `{}` in filters/{}.est.",
        names.crate_name,
        dir.display(),
        names.filter,
        names.filter
    );
    say!("Next: cd {} && {run}", dir.display());
    Ok(())
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(code) => code,
    }
}
