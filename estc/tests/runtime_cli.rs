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
