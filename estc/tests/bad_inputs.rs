//! The bad-input table (issue 15): `estc` run as a process on hostile inputs, written to a
//! temporary directory per case, each with its expected exit status and a part of its
//! message. Across the table: no panic, no `error: error:`, no exit 0 with a non-finite
//! number in an output, an output that an error stopped is not written (or the previous
//! file is left as it was), and inputs are never overwritten.

use std::path::{Path, PathBuf};
use std::process::Command;

/// One case: files to write (name, bytes), the arguments (`{d}` is the case's directory,
/// `{spec}` the shipped tracking spec), the exit status, a part of stderr (or stdout),
/// and the outputs that must be finite when the status is 0 (or unchanged otherwise).
struct Case {
    name: &'static str,
    files: Vec<(&'static str, Vec<u8>)>,
    args: &'static str,
    status: i32,
    message: String,
    outputs: &'static [&'static str],
}

fn spec() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../estimator-spec/specs/tracking.est")
}

/// A clean log: gyro and accelerometer at 25 Hz, the magnetometer every 0.12 s, for 2 s.
fn log_rows() -> Vec<String> {
    let mut rows = Vec::new();
    for k in 0..50 {
        let t = f64::from(k) * 0.04;
        rows.push(format!("{t:.2},gyro,0.01,-0.02,0.005"));
        rows.push(format!("{t:.2},accel,0.05,-0.03,-9.81"));
        if k % 3 == 1 {
            rows.push(format!("{:.2},mag,0.454,0.0,0.891", t + 0.01));
        }
    }
    rows
}

fn log_with(extra: &[&str], end: &str) -> Vec<u8> {
    let mut rows = vec!["t,sensor,x,y,z".to_owned()];
    rows.extend(log_rows());
    rows.extend(extra.iter().map(|s| (*s).to_owned()));
    (rows.join(end) + end).into_bytes()
}

fn log() -> Vec<u8> {
    log_with(&[], "\n")
}

/// Pseudo-random bytes (xorshift), deterministic.
fn garbage(n: usize) -> Vec<u8> {
    let mut x: u64 = 0x2545_f491_4f6c_dd1d;
    (0..n)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x as u8
        })
        .collect()
}

/// The real bench log of the import tests.
fn real_ulog() -> Vec<u8> {
    std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../runtime/tests/data/ulog/sample.ulg"),
    )
    .expect("sample.ulg")
}

/// The bench log with its IMU topic renamed (`sensor_combined` → `sensor_c0mbined`).
fn renamed_imu() -> Vec<u8> {
    let mut b = real_ulog();
    let (from, to) = (b"sensor_combined", b"sensor_c0mbined");
    for k in 0..b.len().saturating_sub(from.len()) {
        if &b[k..k + from.len()] == from {
            b[k..k + from.len()].copy_from_slice(to);
        }
    }
    b
}

fn text(s: &str) -> Vec<u8> {
    s.as_bytes().to_vec()
}

const RUN: &str = "run {spec} --log {d}/log.csv -o {d}/est.csv";
const RUN_CFG: &str = "run {spec} --log {d}/log.csv --config {d}/run.toml -o {d}/est.csv";

fn cases() -> Vec<Case> {
    let spec_text = std::fs::read(spec()).expect("tracking.est");
    let mut non_utf8 = log();
    non_utf8.extend_from_slice(b"2.0,gyro,\xff\xfe,0,0\n2.04,gyro,0,0,0\n");
    let c = |name, files, args, status, message: &str, outputs| Case {
        name,
        files,
        args,
        status,
        message: message.replace("{extra}", &(log_rows().len() + 2).to_string()),
        outputs,
    };
    vec![
        // Hangs: far-off times end the tick loop at the line, at once.
        c(
            "gap of 1e9 s",
            vec![("log.csv", log_with(&["1e9,gyro,0,0,0"], "\n"))],
            RUN,
            1,
            "exceeds the limit of 2 s",
            &["est.csv"],
        ),
        c(
            "row at t = 1e300",
            vec![("log.csv", log_with(&["1e300,gyro,0,0,0"], "\n"))],
            RUN,
            1,
            "log.csv:{extra}: a gap of 1e300 s",
            &["est.csv"],
        ),
        c(
            "gap of 1000 s",
            vec![(
                "log.csv",
                log_with(&["1002,gyro,0,0,0", "1002.04,gyro,0,0,0"], "\n"),
            )],
            RUN,
            1,
            "exceeds the limit",
            &["est.csv"],
        ),
        c(
            "max_gap above its limit",
            vec![("log.csv", log()), ("run.toml", text("max_gap = 1e9"))],
            RUN_CFG,
            1,
            "run.toml:1:11: max_gap",
            &["est.csv"],
        ),
        c(
            "simulate 1e300 s",
            vec![],
            "simulate --profile rest:1e300 -o {d}/sim",
            1,
            "limit is 3600 s",
            &["sim/log.csv"],
        ),
        c(
            "simulate 1e18 boxes",
            vec![],
            "simulate --profile box:1000000000000000000 -o {d}/sim",
            1,
            "limit is 3600 s",
            &["sim/log.csv"],
        ),
        c(
            "simulate at an IMU rate that is not 1 kHz over a whole number",
            vec![],
            "simulate --profile rest:1 --imu-rate 300 -o {d}/sim",
            1,
            "--imu-rate: an IMU rate of 300 Hz: expected 1000 Hz divided by a whole number",
            &["sim/log.csv"],
        ),
        c(
            "a delay beyond the limit",
            vec![
                ("log.csv", log()),
                ("run.toml", text("[delay]\ngps_pos = 60")),
            ],
            RUN_CFG,
            1,
            "run.toml:2:11: delay.gps_pos: 60 is not a delay in [0, 5] s",
            &["est.csv"],
        ),
        c(
            "an unknown IMU mode",
            vec![("log.csv", log()), ("run.toml", text("imu = \"fast\""))],
            RUN_CFG,
            1,
            "run.toml:1:7: imu: unknown variant `fast`",
            &["est.csv"],
        ),
        c(
            "plot of a column whose range overflows",
            vec![(
                "est.csv",
                text("t,q_0,w_0\n0,-1.7e308,1\n1e300,1.7e308,1e308\n"),
            )],
            "plot {d}/est.csv -o {d}/fig",
            0,
            "attitude.png",
            &[],
        ),
        // Silent corruption: absurd values are out of range, the filter keeps running.
        c(
            "gyro 1e308",
            vec![("log.csv", log_with(&["0.5,gyro,1e308,0,0"], "\n"))],
            RUN,
            0,
            "range",
            &["est.csv"],
        ),
        c(
            "accel 1e154",
            vec![("log.csv", log_with(&["0.5,accel,0,1e154,-9.81"], "\n"))],
            RUN,
            0,
            "range",
            &["est.csv"],
        ),
        c(
            "absurd initial rate overflows P",
            vec![("log.csv", log()), ("run.toml", text("[init]\nw = 1e200"))],
            RUN_CFG,
            1,
            "filter is broken",
            &["est.csv"],
        ),
        c(
            "previous output kept when a run fails",
            vec![
                ("log.csv", log_with(&["1e9,gyro,0,0,0"], "\n")),
                ("est.csv", text("previous\n")),
            ],
            RUN,
            1,
            "exceeds the limit",
            &["est.csv"],
        ),
        // Outputs equal to inputs are refused before anything is written.
        c(
            "-o equal to --log",
            vec![("log.csv", log())],
            "run {spec} --log {d}/log.csv -o {d}/./log.csv",
            1,
            "refusing to overwrite",
            &["log.csv"],
        ),
        c(
            "-o equal to --config",
            vec![("log.csv", log()), ("run.toml", text(""))],
            "run {spec} --log {d}/log.csv --config {d}/run.toml -o {d}/run.toml",
            1,
            "the run config",
            &["run.toml"],
        ),
        c(
            "gen own.est -o own.est",
            vec![("own.est", spec_text.clone())],
            "gen {d}/own.est -o {d}/../{n}/own.est",
            2,
            "refusing to overwrite",
            &["own.est"],
        ),
        c(
            "gen -o into a missing directory",
            vec![("own.est", spec_text.clone())],
            "gen {d}/own.est -o {d}/no/such/dir/out.rs",
            2,
            "cannot create a temporary file",
            &[],
        ),
        c(
            "gen --check of a stale module",
            vec![
                ("own.est", spec_text.clone()),
                ("out.rs", text("// an old module\n")),
            ],
            "gen {d}/own.est -o {d}/out.rs --check",
            1,
            "out.rs` is stale: 1 line, the spec generates",
            &["out.rs"],
        ),
        c(
            "gen --check of a missing module",
            vec![("own.est", spec_text.clone())],
            "gen {d}/own.est -o {d}/out.rs --check",
            1,
            "out.rs` does not exist (the spec generates",
            &["out.rs"],
        ),
        c(
            "gen --check with nothing to check",
            vec![("own.est", spec_text)],
            "gen {d}/own.est --check",
            2,
            "--output <OUTPUT>",
            &[],
        ),
        c(
            "plot over its own estimate",
            vec![("attitude.png", text("t,q_0\n0,1\n"))],
            "plot {d}/attitude.png -o {d}",
            1,
            "refusing to overwrite",
            &["attitude.png"],
        ),
        // The run config, validated like the spec.
        c(
            "negative initial variance",
            vec![
                ("log.csv", log()),
                ("run.toml", text("[init_var]\nb_g = -1")),
            ],
            RUN_CFG,
            1,
            "run.toml:2:7: init_var.b_g: -1 is not a positive",
            &["est.csv"],
        ),
        c(
            "zero measurement variance",
            vec![
                ("log.csv", log()),
                ("run.toml", text("[params]\nr_mag = 0")),
            ],
            RUN_CFG,
            1,
            "run.toml:2:9: params.r_mag",
            &["est.csv"],
        ),
        c(
            "negative noise density",
            vec![("log.csv", log()), ("run.toml", text("[params]\nq_w = -1"))],
            RUN_CFG,
            1,
            "params.q_w: -1 is not a finite number ≥ 0",
            &["est.csv"],
        ),
        c(
            "zero quaternion",
            vec![
                ("log.csv", log()),
                ("run.toml", text("[init]\nq = [0, 0, 0, 0]")),
            ],
            RUN_CFG,
            1,
            "non-zero quaternion",
            &["est.csv"],
        ),
        c(
            "NaN gate",
            vec![("log.csv", log()), ("run.toml", text("[gate]\nmag = nan"))],
            RUN_CFG,
            1,
            "run.toml:2:7: gate.mag",
            &["est.csv"],
        ),
        c(
            "every = 0",
            vec![
                ("log.csv", log()),
                ("run.toml", text("[schedule]\naccel_x = { every = 0 }")),
            ],
            RUN_CFG,
            1,
            "schedule.accel_x.every",
            &["est.csv"],
        ),
        c(
            "infinite parameter",
            vec![("log.csv", log()), ("run.toml", text("[params]\ng0 = inf"))],
            RUN_CFG,
            1,
            "params.g0: inf is not a finite number",
            &["est.csv"],
        ),
        c(
            "nested matrix",
            vec![
                ("log.csv", log()),
                (
                    "run.toml",
                    text("[params]\nS_a = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]"),
                ),
            ],
            RUN_CFG,
            1,
            "nested list: expected a flat list",
            &["est.csv"],
        ),
        c(
            "TOML syntax error",
            vec![("log.csv", log()), ("run.toml", text("[params\nr_mag = 1"))],
            RUN_CFG,
            1,
            "run.toml:1:8:",
            &["est.csv"],
        ),
        c(
            "non-UTF-8 config",
            vec![
                ("log.csv", log()),
                ("run.toml", b"[params]\nr_mag = \xff\n".to_vec()),
            ],
            RUN_CFG,
            1,
            "run.toml:2: not UTF-8",
            &["est.csv"],
        ),
        c(
            "negative bound",
            vec![("log.csv", log()), ("run.toml", text("[bound]\ngyro = -1"))],
            RUN_CFG,
            1,
            "run.toml:2:8: bound.gyro",
            &["est.csv"],
        ),
        // Logs.
        c(
            "byte-order mark",
            vec![("log.csv", [&b"\xEF\xBB\xBF"[..], &log()].concat())],
            RUN,
            0,
            "ticks of `tracking`",
            &["est.csv"],
        ),
        c(
            "CR-only line endings",
            vec![("log.csv", log_with(&[], "\r"))],
            RUN,
            0,
            "ticks of `tracking`",
            &["est.csv"],
        ),
        c(
            "CR-only log with a bad row",
            vec![("log.csv", log_with(&["2,gyro,zz,0,0"], "\r"))],
            RUN,
            1,
            "log.csv:{extra}: x: `zz` is not a number",
            &["est.csv"],
        ),
        c(
            "garbage log",
            vec![("log.csv", garbage(4 << 20))],
            RUN,
            1,
            "log.csv:1:",
            &["est.csv"],
        ),
        c(
            "endless log (/dev/zero)",
            vec![],
            "run {spec} --log /dev/zero -o {d}/est.csv --skip-bad-rows",
            1,
            "/dev/zero:1: header: line longer than",
            &["est.csv"],
        ),
        c(
            "endless config (/dev/zero)",
            vec![("log.csv", log())],
            "run {spec} --log {d}/log.csv --config /dev/zero -o {d}/est.csv",
            1,
            "/dev/zero: more than",
            &["est.csv"],
        ),
        c(
            "non-UTF-8 row",
            vec![("log.csv", non_utf8.clone())],
            RUN,
            1,
            "log.csv:{extra}: not UTF-8",
            &["est.csv"],
        ),
        c(
            "non-UTF-8 row skipped",
            vec![("log.csv", non_utf8)],
            "run {spec} --log {d}/log.csv -o {d}/est.csv --skip-bad-rows",
            0,
            "skipped 1 malformed",
            &["est.csv"],
        ),
        // Messages.
        // `estc observe`: an unknown row, a malformed log, a bad profile.
        c(
            "observe: unknown row",
            vec![],
            "observe {spec} --profile rest:1 --rows accel_y,gyro_w",
            1,
            "--rows: `gyro_w` is no row of `tracking`: its rows are gyro_x",
            &[],
        ),
        c(
            "observe: malformed log",
            vec![("log.csv", log_with(&["2.0,gyro,zero,0,0"], "\n"))],
            "observe {spec} --log {d}/log.csv",
            1,
            "log.csv:{extra}:",
            &[],
        ),
        c(
            "observe: unknown profile",
            vec![],
            "observe {spec} --profile bounce",
            1,
            "--profile: unknown profile `bounce`",
            &[],
        ),
        c(
            "invalid spec: one error prefix",
            vec![("log.csv", log()), ("bad.est", text("estimator x;\n"))],
            "run {d}/bad.est --log {d}/log.csv -o {d}/est.csv",
            1,
            "bad.est:1:1",
            &["est.csv"],
        ),
        c(
            "plot with no known column",
            vec![("est.csv", text("t,speed,depth\n0,1,2\n"))],
            "plot {d}/est.csv -o {d}/fig",
            1,
            "est.csv: nothing to plot: expected some of the columns q_0…q_3",
            &[],
        ),
        c(
            "calibrate on one attitude",
            vec![("log.csv", log())],
            "calibrate accel {d}/log.csv",
            1,
            "does not cover enough attitudes",
            &[],
        ),
        c(
            "import of a file that is not a ULog",
            vec![("x.ulg", garbage(4096))],
            "import ulog {d}/x.ulg -o {d}/out",
            1,
            "x.ulg: not a ULog file",
            &["out/log.csv"],
        ),
        c(
            "import of a missing file",
            vec![],
            "import ulog {d}/none.ulg -o {d}/out",
            1,
            "none.ulg: No such file",
            &["out/log.csv"],
        ),
        c(
            "import of a log without an IMU topic",
            vec![("no_imu.ulg", renamed_imu())],
            "import ulog {d}/no_imu.ulg -o {d}/out",
            1,
            "the log has no `sensor_combined` (gyro_rad, accelerometer_m_s2) or `vehicle_imu`",
            &["out/log.csv", "out/reference.csv"],
        ),
        c(
            "import of a cut log",
            vec![("cut.ulg", real_ulog()[..1_000_000].to_vec())],
            "import ulog {d}/cut.ulg -o {d}/out",
            1,
            "`--partial` imports the messages before it",
            &["out/log.csv"],
        ),
        c(
            "compare without attitude columns",
            vec![
                ("est.csv", text("t,w_0\n0,1\n")),
                ("ref.csv", text("t,q_0\n0,1\n")),
            ],
            "compare {d}/est.csv {d}/ref.csv",
            1,
            "both files need the attitude columns q_0, q_1, q_2, q_3",
            &[],
        ),
        c(
            "compare over an empty window",
            vec![],
            "compare {d}/est.csv {d}/ref.csv --from 5 --to 1",
            1,
            "an empty window",
            &[],
        ),
        c(
            "compare plotting over its estimate",
            vec![("est.csv", text("t,q_0,q_1,q_2,q_3\n0,1,0,0,0\n"))],
            "compare {d}/est.csv {d}/est.csv --plot {d}/est.csv",
            1,
            "refusing to overwrite an input",
            &["est.csv"],
        ),
        c(
            "calibrate mag on one attitude",
            vec![("log.csv", log())],
            "calibrate mag {d}/log.csv",
            1,
            "does not cover enough attitudes",
            &[],
        ),
    ]
}

/// The numbers of a CSV output that are not finite (header and first column aside).
fn non_finite(file: &Path) -> usize {
    let text = std::fs::read_to_string(file).unwrap_or_default();
    text.lines()
        .skip(1)
        .flat_map(|l| l.split(',').skip(1))
        .filter(|v| !v.trim().parse::<f64>().is_ok_and(f64::is_finite))
        .count()
}

fn run_case(case: &Case, root: &Path, k: usize) {
    let n = format!("case{k}");
    let d = root.join(&n);
    std::fs::create_dir_all(&d).expect("case dir");
    for (name, bytes) in &case.files {
        std::fs::write(d.join(name), bytes).expect("write input");
    }
    let before: Vec<Option<Vec<u8>>> = case
        .outputs
        .iter()
        .map(|o| std::fs::read(d.join(o)).ok())
        .collect();
    let spec = spec();
    let args: Vec<String> = case
        .args
        .split(' ')
        .map(|a| {
            a.replace("{d}", d.to_str().expect("utf-8"))
                .replace("{n}", &n)
                .replace("{spec}", spec.to_str().expect("utf-8"))
        })
        .collect();
    let out = Command::new(env!("CARGO_BIN_EXE_estc"))
        .args(&args)
        .output()
        .expect("estc runs");
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    let what = format!(
        "{}: {args:?}\nstdout: {stdout}\nstderr: {stderr}",
        case.name
    );
    assert_eq!(out.status.code(), Some(case.status), "{what}");
    assert!(
        stderr.contains(&case.message) || stdout.contains(&case.message),
        "{what}\nexpected `{}`",
        case.message
    );
    assert!(
        !stderr.contains("panicked") && !stderr.contains("error: error:"),
        "{what}"
    );
    for (o, was) in case.outputs.iter().zip(before) {
        let p = d.join(o);
        if case.status == 0 {
            assert!(p.exists(), "{what}: no {o}");
            assert_eq!(non_finite(&p), 0, "{what}: {o} has non-finite numbers");
        } else {
            assert_eq!(std::fs::read(&p).ok(), was, "{what}: {o} was changed");
        }
    }
}

#[test]
fn every_bad_input_gets_its_status_and_message_and_nothing_is_corrupted() {
    let root = std::env::temp_dir().join(format!("estc_bad_inputs_{}", std::process::id()));
    for (k, case) in cases().iter().enumerate() {
        run_case(case, &root, k);
    }
    let _ = std::fs::remove_dir_all(&root);
}

/// Standard output that cannot be written: a reader that has gone (`estc gen … | head -1`)
/// stops `estc` quietly with a shell's SIGPIPE status, 141; a full device is an error with
/// status 1. Neither panics.
#[test]
fn an_unwritable_stdout_stops_estc_without_a_panic() {
    use std::process::Stdio;
    let estc = || {
        let mut c = Command::new(env!("CARGO_BIN_EXE_estc"));
        c.arg("gen").arg(spec()).stderr(Stdio::piped());
        c
    };
    let mut closed = estc().stdout(Stdio::piped()).spawn().expect("estc runs");
    drop(closed.stdout.take());
    let closed = closed.wait_with_output().expect("estc ends");
    let full = std::fs::File::create("/dev/full").map(|f| estc().stdout(f).output());
    let mut cases = vec![(closed, 141, "")];
    if let Ok(full) = full {
        cases.push((
            full.expect("estc runs"),
            1,
            "cannot write to standard output",
        ));
    }
    for (out, status, message) in cases {
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(status), "{stderr}");
        assert!(
            stderr.contains(message) && !stderr.contains("panicked"),
            "{stderr}"
        );
    }
}
