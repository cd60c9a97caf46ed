//! End to end, as a user would: `estc simulate --sensors calibration` → `estc calibrate`
//! → its `[params]` block as a run config → `estc run` → `estc plot`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use estimator_runtime::experiments::calibration_sensors;
use estimator_runtime::filter::by_name;
use estimator_runtime::run::RunConfig;

fn estc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_estc"))
        .args(args)
        .output()
        .expect("estc runs")
}

fn stdout(o: &Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("estc_runtime_cli_{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("dir");
    d
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

#[test]
fn calibrate_then_run_with_the_fit_then_plot() {
    let d = dir();
    let sim = d.join("sim");
    stdout(&estc(&[
        "simulate",
        "--profile",
        "box:1",
        "--sensors",
        "calibration",
        "-o",
        s(&sim),
    ]));
    let log = sim.join("log.csv");
    let out = stdout(&estc(&["calibrate", "accel", s(&log)]));
    // The printed block is a run config for the tracking filters, with the fitted gains
    // near the injected ones (the fit's standard errors are ≈ 1e-3 on this log).
    let toml = out
        .split_once("[params]")
        .map(|(_, rest)| format!("[params]{rest}"))
        .expect("a [params] block");
    let cfg = RunConfig::from_toml(&toml).expect("parses");
    let mut f = by_name("gyro_calibration").expect("filter");
    cfg.apply(&mut *f).expect("applies");
    let s_a = f.param("S_a").expect("S_a");
    let injected = calibration_sensors().accel.s;
    for i in 0..3 {
        assert!((s_a[4 * i] - injected[i][i]).abs() < 0.01, "{s_a:?}");
    }
    let mag = stdout(&estc(&["calibrate", "mag", s(&log)]));
    assert!(mag.contains("radius") && mag.contains("dip angle"), "{mag}");

    let cfg_file = d.join("run.toml");
    std::fs::write(&cfg_file, toml).expect("write");
    let est = d.join("est.csv");
    let spec =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../estimator-spec/specs/gyro_calibration.est");
    stdout(&estc(&[
        "run",
        s(&spec),
        "--log",
        s(&log),
        "--config",
        s(&cfg_file),
        "-o",
        s(&est),
    ]));
    let plots = d.join("plots");
    let listed = stdout(&estc(&[
        "plot",
        s(&est),
        "--truth",
        s(&sim.join("truth.csv")),
        "-o",
        s(&plots),
    ]));
    for name in [
        "attitude",
        "rates",
        "gyro_drifts",
        "gyro_gains",
        "gyro_misalignments",
        "variances",
    ] {
        let png = plots.join(format!("{name}.png"));
        assert!(listed.contains(s(&png)), "{listed}");
        let bytes = std::fs::read(&png).expect("png");
        assert!(bytes.starts_with(b"\x89PNG"), "{name}");
    }
    // An unknown sensor is a usage error, not a panic.
    let bad = estc(&["calibrate", "gyro", s(&log)]);
    assert_eq!(bad.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&d);
}

/// The shipped tracking spec with noise on `v` and `q` and a barometer row: a spec no
/// module was compiled from.
fn own_spec() -> String {
    let shipped = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../estimator-spec/specs/tracking.est"),
    )
    .expect("shipped spec");
    let with_noise = shipped
        .replace(
            "state v: vec3 {\n",
            "state v: vec3 {\n    noise density = 0.01;\n",
        )
        .replace(
            "state q: quat {\n",
            "state q: quat {\n    noise density = 1e-6;\n",
        );
    assert_ne!(with_noise, shipped, "the edit applies");
    format!(
        "{with_noise}\n/// Barometric altitude: up is −z in NED.\n\
         measurement baro: scalar {{\n    model = -r[2];\n    variance = 0.25;\n}}\n"
    )
}

#[test]
fn any_spec_runs_and_the_interpreter_writes_the_compiled_estimates() {
    // A directory of its own: the other test of this file removes `dir()` when done.
    let d = std::env::temp_dir().join(format!("estc_any_spec_{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("dir");
    let sim = d.join("sim");
    stdout(&estc(&["simulate", "--profile", "box:1", "-o", s(&sim)]));
    let log = sim.join("log.csv");
    let shipped =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../estimator-spec/specs/tracking.est");
    let (compiled, interpreted) = (d.join("compiled.csv"), d.join("interpreted.csv"));
    let run = |spec: &Path, out: &Path, extra: &[&str]| {
        let mut args = vec!["run", s(spec), "--log", s(&log), "-o", s(out)];
        args.extend_from_slice(extra);
        let o = estc(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    assert!(run(&shipped, &compiled, &[]).contains("(compiled)"));
    assert!(run(&shipped, &interpreted, &["--interpret"]).contains("(interpreted)"));
    let (a, b) = (
        std::fs::read(&compiled).expect("compiled estimates"),
        std::fs::read(&interpreted).expect("interpreted estimates"),
    );
    assert!(a.len() > 10_000);
    assert!(
        a == b,
        "the interpreted run wrote other estimates than the compiled one"
    );

    let own = d.join("own.est");
    std::fs::write(&own, own_spec()).expect("write spec");
    let estimates = d.join("own.csv");
    let report = run(&own, &estimates, &[]);
    assert!(
        report.contains("(interpreted)") && report.contains("baro"),
        "{report}"
    );
    let text = std::fs::read_to_string(&estimates).expect("estimates");
    let mut lines = text.lines();
    let header = lines.next().expect("header");
    assert!(
        header.starts_with("t,r_0,") && header.contains("var_q_3"),
        "{header}"
    );
    let rows: Vec<&str> = lines.collect();
    assert!(rows.len() > 1000, "{} estimate rows", rows.len());
    for row in &rows {
        for v in row.split(',') {
            let v: f64 = v.parse().expect("a number");
            assert!(v.is_finite(), "{row}");
        }
    }
    // The noise on v and q is in the model: its variances differ from the shipped run's.
    assert_ne!(text.as_bytes(), a.as_slice());
    view_of_an_own_spec_run(&d, &estimates, &sim.join("truth.csv"), rows.len());
    let _ = std::fs::remove_dir_all(&d);
}

/// The real logs the runtime's import tests use (`runtime/tests/data/ulog/`).
fn ulog(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../runtime/tests/data/ulog")
        .join(name)
}

fn tracking_spec() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../estimator-spec/specs/tracking.est")
}

/// `estc import ulog`, then `estc run` of the shipped tracking spec with the run.toml the
/// import wrote; the estimate's directory.
fn import_and_run(log: &str, d: &Path, extra: &[&str]) -> (PathBuf, String) {
    let out = stdout(&estc(&["import", "ulog", s(&ulog(log)), "-o", s(d)]));
    let (est, spec) = (d.join("est.csv"), tracking_spec());
    let (log_csv, config) = (d.join("log.csv"), d.join("run.toml"));
    let mut args = vec![
        "run",
        s(&spec),
        "--log",
        s(&log_csv),
        "--config",
        s(&config),
        "-o",
        s(&est),
    ];
    args.extend_from_slice(extra);
    let o = estc(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    (est, out)
}

/// The attitude angle and position-norm RMS of `est` against `d/reference.csv`.
fn errors(est: &Path, d: &Path, from: f64, to: Option<f64>) -> (f64, f64) {
    use estimator_runtime::compare::{compare, Window};
    use estimator_runtime::log::read_table;
    let e = read_table(est).expect("estimate");
    let r = read_table(&d.join("reference.csv")).expect("reference");
    let c = compare(&e, &r, &Window::new(Some(from), to).expect("window")).expect("compares");
    (c.attitude_stats()[3].rms, c.position_stats()[3].rms)
}

#[test]
fn the_real_bench_log_imported_and_run_agrees_with_its_onboard_estimate() {
    let d = std::env::temp_dir().join(format!("estc_ulog_bench_{}", std::process::id()));
    let (est, out) = import_and_run("sample.ulg", &d, &[]);
    // The field direction is printed as the run config takes it, and written there.
    let line = out
        .lines()
        .find(|l| l.starts_with("m_ned = ["))
        .expect("m_ned printed");
    let cfg = std::fs::read_to_string(d.join("run.toml")).expect("run.toml");
    assert!(cfg.contains(line) && cfg.contains("q_a = 0.0"), "{cfg}");
    // The targets, met with the import's run.toml (m_ned found at rest through
    // the onboard attitude; no GPS, so the acceleration pinned) and the 248 Hz IMU's
    // variances scaled to the spec's 25 Hz (`imu = "scale"`), the attitude aligned from
    // the first 0.5 s (`[align]`): measured 0.13° RMS after 20 s (yaw 0.13°, roll and
    // pitch 0.03°) and 0.87° during the handled motion
    // (2–8 s), against PX4's attitude_estimator_q in `vehicle_attitude`.
    let (after, _) = errors(&est, &d, 20.0, None);
    let (moving, _) = errors(&est, &d, 2.0, Some(8.0));
    assert!(after < 1.0, "{after}° RMS after 20 s");
    assert!(moving < 3.0, "{moving}° RMS during 2–8 s");
    // The AHRS spec with the import's ahrs.toml (m_ned alone): measured 0.14° and 0.92°.
    let ahrs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../estimator-spec/specs/ahrs.est");
    let ahrs_est = d.join("ahrs.csv");
    let o = estc(&[
        "run",
        s(&ahrs),
        "--log",
        s(&d.join("log.csv")),
        "--config",
        s(&d.join("ahrs.toml")),
        "-o",
        s(&ahrs_est),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        out.contains("ahrs.toml"),
        "the import suggests the AHRS: {out}"
    );
    let (after, _) = errors(&ahrs_est, &d, 20.0, None);
    let (moving, _) = errors(&ahrs_est, &d, 2.0, Some(8.0));
    assert!(after < 1.0, "AHRS: {after}° RMS after 20 s");
    assert!(moving < 3.0, "AHRS: {moving}° RMS during 2–8 s");
    // The same through the command, with its figure.
    let png = d.join("compare.png");
    let table = stdout(&estc(&[
        "compare",
        s(&est),
        s(&d.join("reference.csv")),
        "--from",
        "20",
        "--plot",
        s(&png),
    ]));
    assert!(table.contains("roll") && table.contains("yaw"), "{table}");
    assert!(table.contains("position: not in both files"), "{table}");
    assert!(std::fs::read(&png).expect("png").starts_with(b"\x89PNG"));
    // The reference against itself: every error 0.
    let r = d.join("reference.csv");
    let itself = stdout(&estc(&["compare", s(&r), s(&r)]));
    let zeros = itself
        .lines()
        .filter(|l| l.ends_with("0.000     0.000"))
        .count();
    assert_eq!(zeros, 4, "{itself}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_sitl_log_with_gps_runs_and_compares_in_attitude_and_position() {
    let d = std::env::temp_dir().join(format!("estc_ulog_sitl_{}", std::process::id()));
    let (est, _) = import_and_run("sample_px4_events.ulg", &d, &[]);
    let cfg = std::fs::read_to_string(d.join("run.toml")).expect("run.toml");
    assert!(
        !cfg.contains("q_a"),
        "with GPS the spec's tuning is kept: {cfg}"
    );
    assert!(!d.join("ahrs.toml").exists(), "with GPS no AHRS config");
    // Simulated sensors, against EKF2's estimate: measured 0.26° RMS after 10 s (GPS
    // from 9.2 s) and 0.15 m of position RMS, mostly height (EKF2 also fuses the
    // barometer); 0.24° and 0.12 m with every 250 Hz sample at the 25 Hz variance. Bounds: about twice the measured values, which are far below the
    // spec's own GPS noise (σ = 2 m): a broken transform or frame would be metres off.
    let (attitude, position) = errors(&est, &d, 10.0, None);
    assert!(attitude < 0.5, "{attitude}° RMS after 10 s");
    assert!(position < 0.3, "{position} m RMS after 10 s");
    // Every 25th estimate row: the same rows as the full run's 0th, 25th, …
    let every = d.join("every.csv");
    let o = estc(&[
        "run",
        s(&tracking_spec()),
        "--log",
        s(&d.join("log.csv")),
        "--config",
        s(&d.join("run.toml")),
        "--every",
        "25",
        "-o",
        s(&every),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let full = std::fs::read_to_string(&est).expect("full");
    let some = std::fs::read_to_string(&every).expect("every");
    let full_rows: Vec<&str> = full.lines().collect();
    let want: Vec<&str> = std::iter::once(full_rows[0])
        .chain(full_rows[1..].iter().step_by(25).copied())
        .collect();
    assert_eq!(some.lines().collect::<Vec<_>>(), want);
    assert_eq!(want.len() - 1, 7783usize.div_ceil(25));
    let bad = estc(&[
        "run",
        s(&tracking_spec()),
        "--log",
        s(&d.join("log.csv")),
        "--every",
        "0",
        "-o",
        s(&every),
    ]);
    assert_eq!(bad.status.code(), Some(2), "--every 0 is a usage error");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_import_never_writes_over_its_input_and_bad_logs_are_errors() {
    let d = std::env::temp_dir().join(format!("estc_ulog_bad_{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("dir");
    // The ULog file named like an output, in the output directory: refused, untouched.
    let input = d.join("log.csv");
    std::fs::copy(ulog("sample_px4_events.ulg"), &input).expect("copy");
    let before = std::fs::read(&input).expect("read");
    let o = estc(&["import", "ulog", s(&input), "-o", s(&d)]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("refusing to overwrite an input"), "{err}");
    assert_eq!(std::fs::read(&input).expect("read"), before);
    // A cut log is an error pointing at --partial, which imports what is there.
    let real = std::fs::read(ulog("sample.ulg")).expect("read");
    let cut = d.join("cut.ulg");
    std::fs::write(&cut, &real[..real.len() / 2]).expect("write");
    let out = d.join("cut");
    let o = estc(&["import", "ulog", s(&cut), "-o", s(&out)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.starts_with("error: ") && err.contains("--partial"),
        "{err}"
    );
    assert!(!out.join("log.csv").exists());
    let text = stdout(&estc(&[
        "import",
        "ulog",
        s(&cut),
        "-o",
        s(&out),
        "--partial",
    ]));
    assert!(
        text.contains("warning: the log ends in the middle of a record"),
        "{text}"
    );
    assert!(out.join("log.csv").exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// A magnetometer log in tesla (a 48 µT field, 1 µT of hard iron) turned through
/// rotations of at most `max_deg` about each axis.
fn tesla_log(max_deg: f64) -> String {
    use estimator_runtime::math::{dcm, mat_vec, quat_exp};
    let dip = 63f64.to_radians();
    let m = [48e-6 * dip.cos(), 0.0, 48e-6 * dip.sin()];
    let mut text = String::from("t,sensor,x,y,z\n");
    let steps = 6;
    let mut t = 0.0;
    for i in 0..=steps {
        for j in 0..=steps {
            for k in 0..=steps {
                let a = |s: i32| (f64::from(s) / f64::from(steps) * 2.0 - 1.0) * max_deg;
                let q = quat_exp([a(i), a(j), a(k)].map(f64::to_radians));
                let v = mat_vec(&dcm(q), m);
                text.push_str(&format!(
                    "{t},mag,{:e},{:e},{:e}\n",
                    v[0] + 1e-6,
                    v[1],
                    v[2]
                ));
                t += 0.01;
            }
        }
    }
    text
}

#[test]
fn calibrate_prints_significant_digits_in_any_unit_and_warns_on_a_small_rotation() {
    let d = std::env::temp_dir().join(format!("estc_calib_tesla_{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("dir");
    for (max_deg, warned) in [(25.0, true), (180.0, false)] {
        let log = d.join(format!("mag{max_deg}.csv"));
        std::fs::write(&log, tesla_log(max_deg)).expect("write");
        let o = estc(&["calibrate", "mag", s(&log)]);
        let (out, err) = (stdout(&o), String::from_utf8_lossy(&o.stderr).into_owned());
        assert_eq!(
            err.contains("warning: the readings cover too little"),
            warned,
            "{err}"
        );
        // The centre's x is the 1 µT of hard iron: printed as 1e-6, not 0.000001.
        let centre = out
            .lines()
            .find(|l| l.starts_with("centre"))
            .expect("centre");
        assert!(centre.starts_with("centre (bias): [1e-6, "), "{centre}");
        let radius = out
            .lines()
            .find(|l| l.starts_with("radius"))
            .expect("radius");
        assert!(
            radius.starts_with("radius (field norm): 4.8e-5 ± "),
            "{radius}"
        );
        assert!(!out.contains("0.00000"), "{out}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// `estc simulate --imu-rate 250`: the IMU at 250 Hz, √10 times its 25 Hz noise per
/// sample; `estc run` scales the IMU variances to the spec's period and says so, and a
/// GPS delay in the run config is fused at its own time.
#[test]
fn a_250_hz_simulation_runs_with_the_25_hz_tuning_and_a_late_gps() {
    let d = std::env::temp_dir().join(format!("estc_rates_{}", std::process::id()));
    let sim = d.join("sim");
    let out = stdout(&estc(&[
        "simulate",
        "--profile",
        "rest:3",
        "--imu-rate",
        "250",
        "--sensors",
        "disturbed",
        "-o",
        s(&sim),
    ]));
    assert!(out.contains("751 ticks"), "{out}");
    let config = d.join("late.toml");
    std::fs::write(&config, "[delay]\ngps_pos = 0.2\ngps_vel = 0.2\n").expect("config");
    let est = d.join("est.csv");
    let o = estc(&[
        "run",
        s(&tracking_spec()),
        "--log",
        s(&sim.join("log.csv")),
        "--config",
        s(&config),
        "-o",
        s(&est),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("imu: `gyro` at 250 Hz, the spec's period 0.04 s: its variance ×10"),
        "{err}"
    );
    assert!(
        err.contains("delayed: 6 samples fused at their own time"),
        "{err}"
    );
    assert!(err.contains("751 ticks"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

/// `estc view` of the run of a spec of one's own, against the simulated truth; and its
/// errors: an output over an input, a log given as an estimate, no quaternion.
fn view_of_an_own_spec_run(d: &Path, estimates: &Path, truth: &Path, rows: usize) {
    let page = d.join("view.html");
    let out = stdout(&estc(&[
        "view",
        s(estimates),
        "--truth",
        s(truth),
        "-o",
        s(&page),
    ]));
    assert!(
        out.contains(&format!("of {rows} rows (attitude `q`, truth ghost, σ")),
        "{out}"
    );
    let html = std::fs::read_to_string(&page).expect("page");
    assert!(html.starts_with("<!DOCTYPE html>") && html.contains("\"block\":\"q\""));
    let log = d.join("sim/log.csv");
    let no_q = d.join("rates.csv");
    std::fs::write(&no_q, "t,w_0,w_1,w_2\n0,0,0,0\n").expect("write");
    for (args, want) in [
        (
            vec![s(estimates), "-o", s(estimates)],
            "refusing to overwrite",
        ),
        (
            vec![s(estimates), "--truth", s(truth), "-o", s(truth)],
            "the truth",
        ),
        (vec![s(&log), "-o", s(&page)], "log.csv:2: sensor: `"),
        (
            vec![s(&no_q), "-o", s(&page)],
            "rates.csv: no attitude quaternion",
        ),
    ] {
        let o = estc(&[&["view"], args.as_slice()].concat());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(err.starts_with("error: ") && err.contains(want), "{err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    assert_eq!(std::fs::read_to_string(&page).expect("page"), html);
}

/// `estc montecarlo`: two seeds of test 1 write their summary and figure; an unknown
/// experiment and zero runs are errors that say what is expected.
#[test]
fn montecarlo_writes_its_summary_and_refuses_bad_arguments() {
    let d = dir().join("mc");
    let out = stdout(&estc(&[
        "montecarlo",
        "--runs",
        "2",
        "--experiment",
        "test1",
        "-o",
        s(&d),
    ]));
    assert!(
        out.contains("2 runs") && out.contains("| NEES | 18 |"),
        "{out}"
    );
    let md = std::fs::read_to_string(d.join("montecarlo.md")).expect("summary");
    assert!(
        md.contains("| gyro |") && md.contains("| gps_vel |"),
        "{md}"
    );
    let png = std::fs::read(d.join("nees.png")).expect("figure");
    assert_eq!(&png[..4], b"\x89PNG");
    for (args, says) in [
        (&["--experiment", "test99"][..], "expected one of test1"),
        (&["--runs", "0"][..], "at least 1"),
    ] {
        let mut all = vec!["montecarlo", "-o", s(&d)];
        all.extend(args);
        let o = estc(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(says), "{args:?}: {err}");
    }
}
