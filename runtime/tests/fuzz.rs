//! A bounded fuzz of the log reader, the run config and the run loop: the checked-in
//! corpus of nasty inputs (`tests/corpus/`: `log_*` logs, `config_*.toml` configs) and a
//! few hundred generated ones (proptest, fixed case counts, no persistence). Properties:
//! nothing panics; every error is located (a log error names its line, a config error its
//! line and column); a run that succeeds has only finite estimates, and one that fails
//! names the sample it stopped at.

use std::path::{Path, PathBuf};

use estimator_runtime::filter::by_name;
use estimator_runtime::log::{read_log, BadRows, SensorLog};
use estimator_runtime::run::{run, RunConfig};
use proptest::prelude::*;

fn corpus() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("tests/corpus")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .collect();
    files.sort();
    assert!(files.len() >= 10, "corpus: {} files", files.len());
    files
}

fn is(p: &Path, prefix: &str) -> bool {
    p.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.starts_with(prefix))
}

/// Reads `file` in both modes and runs what reads with `config`; checks the properties.
fn check_log(file: &Path, config: &RunConfig) {
    for bad in [BadRows::Fail, BadRows::Skip] {
        match read_log(file, bad) {
            Ok((log, _)) => check_run(&log, config, &file.display().to_string()),
            Err(e) => {
                assert!(e.line >= 1, "{}: unlocated: {e}", file.display());
                assert!(
                    e.to_string().len() < 600,
                    "{}: long message: {e}",
                    file.display()
                );
            }
        }
    }
}

/// Runs the tracking filter on `log`: finite estimates, or an error at a sample.
fn check_run(log: &SensorLog, config: &RunConfig, what: &str) {
    let mut f = by_name("tracking").expect("tracking");
    let Ok(plan) = config.apply(&mut *f) else {
        return;
    };
    match run(&mut *f, log, &plan, &mut |_, _| {}) {
        Ok(r) => {
            for row in &r.estimates.rows {
                assert!(
                    row.iter().all(|v| v.is_finite()),
                    "{what}: non-finite estimate"
                );
            }
        }
        Err(e) => assert!(
            e.at.is_some() || e.reason.contains("to tick the filter"),
            "{what}: {e}"
        ),
    }
}

/// Parses and applies `text`: errors located.
fn check_config(text: &str, what: &str) -> Option<RunConfig> {
    let cfg = match RunConfig::parse(text) {
        Ok(c) => c,
        Err(e) => {
            assert!(e.line >= 1 && e.column >= 1, "{what}: unlocated: {e}");
            return None;
        }
    };
    let mut f = by_name("tracking").expect("tracking");
    match cfg.apply(&mut *f) {
        Ok(_) => Some(cfg),
        Err(e) => {
            assert!(e.line >= 1 && !e.key.is_empty(), "{what}: unlocated: {e}");
            None
        }
    }
}

/// A short valid log: 10 gyro ticks and accelerometer samples.
fn short_log() -> SensorLog {
    let mut log = SensorLog::default();
    for k in 0..10 {
        let t = f64::from(k) * 0.04;
        log.push(t, "gyro", [0.01, 0.0, 0.0]);
        log.push(t, "accel", [0.0, 0.0, -9.81]);
    }
    log
}

#[test]
fn the_corpus_never_panics_and_every_error_is_located() {
    let files = corpus();
    for file in files.iter().filter(|p| is(p, "log_")) {
        check_log(file, &RunConfig::default());
    }
    for file in files.iter().filter(|p| is(p, "config_")) {
        if let Ok(cfg) = RunConfig::load(file) {
            check_config_applies(&cfg, file);
        } else {
            let e = RunConfig::load(file).map(|_| ()).expect_err("fails");
            let prefix = format!("{}:", file.display());
            assert!(e.starts_with(&prefix), "{e}");
            let rest = &e[prefix.len()..];
            assert!(
                rest.starts_with(|c: char| c.is_ascii_digit()),
                "unlocated: {e}"
            );
        }
    }
}

fn check_config_applies(cfg: &RunConfig, file: &Path) {
    let mut f = by_name("tracking").expect("tracking");
    match cfg.apply(&mut *f) {
        Ok(_) => check_run(&short_log(), cfg, &file.display().to_string()),
        Err(e) => assert!(e.line >= 1, "{}: unlocated: {e}", file.display()),
    }
}

/// A log line: a row with extreme fields, or noise.
fn log_line() -> impl Strategy<Value = Vec<u8>> {
    let number = prop_oneof![
        Just("0".to_owned()),
        Just("NaN".to_owned()),
        Just("inf".to_owned()),
        Just("1e308".to_owned()),
        Just("-1e154".to_owned()),
        Just("1e300".to_owned()),
        Just("".to_owned()),
        any::<f64>().prop_map(|v| v.to_string()),
        (-50.0..50.0f64).prop_map(|v| v.to_string()),
    ];
    let sensor = prop_oneof![
        Just("gyro"),
        Just("accel"),
        Just("mag"),
        Just("gps_pos"),
        Just("sonar"),
        Just("gy ro"),
        Just(""),
    ];
    let time = prop_oneof![
        (0.0..5.0f64).prop_map(|t| t.to_string()),
        Just("1e300".to_owned()),
        Just("-1e9".to_owned()),
        Just("nan".to_owned()),
    ];
    prop_oneof![
        6 => (time, sensor, number.clone(), number.clone(), number)
            .prop_map(|(t, s, x, y, z)| format!("{t},{s},{x},{y},{z}").into_bytes()),
        1 => prop::collection::vec(any::<u8>(), 0..40),
        1 => "[ -~]{0,40}".prop_map(String::into_bytes),
    ]
}

/// A log file: an optional BOM, a header (usually right), lines joined by any ending.
fn log_bytes() -> impl Strategy<Value = Vec<u8>> {
    let ending = prop_oneof![Just(&b"\n"[..]), Just(&b"\r"[..]), Just(&b"\r\n"[..])];
    (
        any::<bool>(),
        prop_oneof![4 => Just("t,sensor,x,y,z"), 1 => Just("t,sensor,x,y")],
        prop::collection::vec(log_line(), 0..30),
        ending,
    )
        .prop_map(|(bom, header, lines, end)| {
            let mut out = if bom {
                b"\xEF\xBB\xBF".to_vec()
            } else {
                Vec::new()
            };
            out.extend_from_slice(header.as_bytes());
            for l in lines {
                out.extend_from_slice(end);
                out.extend_from_slice(&l);
            }
            out
        })
}

/// A config text: sections and keys the config knows (and some it does not), with
/// nasty values.
fn config_text() -> impl Strategy<Value = String> {
    let value = prop_oneof![
        Just("nan"),
        Just("inf"),
        Just("-inf"),
        Just("0"),
        Just("-1"),
        Just("1e300"),
        Just("1e-3"),
        Just("2"),
        Just("[0, 0, 0, 0]"),
        Just("[1, 0, 0]"),
        Just("[[1, 0], [0, 1]]"),
        Just("\"gyro\""),
        Just("{ every = 0 }"),
        Just("{ every = 3, phase = 1 }"),
        Just("[\"gyro_z\", \"sonar\"]"),
        Just("true"),
        Just("["),
    ];
    let key = prop_oneof![
        Just("q"),
        Just("q_0"),
        Just("w"),
        Just("b_g"),
        Just("r_mag"),
        Just("q_b_g"),
        Just("gate_mag"),
        Just("m_ned"),
        Just("S_a"),
        Just("mag"),
        Just("gyro"),
        Just("accel_x"),
        Just("max_gap"),
        Just("tick"),
        Just("timing"),
        Just("disable"),
        Just("inhibit"),
        Just("nope"),
    ];
    let section = prop_oneof![
        Just(""),
        Just("[params]"),
        Just("[init]"),
        Just("[init_var]"),
        Just("[gate]"),
        Just("[bound]"),
        Just("[schedule]"),
        Just("[[params]]"),
        Just("[nope]"),
    ];
    prop::collection::vec((section, prop::collection::vec((key, value), 0..4)), 0..4).prop_map(
        |sections| {
            let mut text = String::new();
            let mut seen = std::collections::BTreeSet::new();
            for (s, kvs) in sections {
                text.push_str(s);
                text.push('\n');
                for (k, v) in kvs {
                    // Duplicate keys are a TOML error; keep most documents parseable.
                    if seen.insert(format!("{s}{k}")) {
                        text.push_str(&format!("{k} = {v}\n"));
                    }
                }
            }
            text
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 200,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn generated_logs_never_panic_and_errors_are_located(bytes in log_bytes()) {
        let dir = std::env::temp_dir().join(format!("runtime_fuzz_{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let file = dir.join("log.csv");
        std::fs::write(&file, &bytes).expect("write");
        check_log(&file, &RunConfig::default());
    }

    #[test]
    fn generated_configs_never_panic_and_errors_are_located(text in config_text()) {
        if let Some(cfg) = check_config(&text, &text) {
            check_run(&short_log(), &cfg, &text);
        }
    }
}
