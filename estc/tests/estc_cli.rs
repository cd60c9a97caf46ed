//! `estc` end to end: the binary run as a process on the specs of `estimator-spec/specs/`
//! (and on malformed copies written to a temporary directory), its exit codes and output;
//! `estc gen` byte-identical to the library's emitter and to itself.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use codegen::emit::rust_module;
use codegen::lower::program::RankOneStyle;
use estimator_spec::model::{Estimator, Precision};

fn specs_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../estimator-spec/specs")
}

fn tracking() -> PathBuf {
    specs_dir().join("tracking.est")
}

fn spec_files() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(specs_dir())
        .expect("specs directory")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "est"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no spec");
    files
}

fn load(path: &Path) -> Estimator {
    estimator_spec::load_file(path)
        .unwrap_or_else(|d| panic!("{}:\n{}", path.display(), d.render(false)))
}

fn estc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_estc"))
        .args(args)
        .output()
        .expect("estc runs")
}

fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn path_str(p: &Path) -> &str {
    p.to_str().expect("UTF-8 path")
}

/// A fresh directory for this test's files.
fn temp_dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("estc_cli_{}_{test}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

#[test]
fn check_accepts_every_spec() {
    for path in spec_files() {
        let out = estc(&["check", path_str(&path)]);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}: {}",
            path.display(),
            stderr(&out)
        );
        assert!(stdout(&out).contains(": ok"), "{}", stdout(&out));
    }
}

/// 1-based line and column (in characters) of the first occurrence of `token` in `text`.
fn location(text: &str, token: &str) -> (usize, usize) {
    let at = text.find(token).expect("token in the source");
    let before = &text[..at];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, text[line_start..at].chars().count() + 1)
}

#[test]
fn check_rejects_malformed_specs_with_file_line_col() {
    let tracking_src = std::fs::read_to_string(tracking()).expect("tracking.est");
    // (file, source, the token the diagnostic must point at)
    let cases = [
        (
            "unknown_name.est",
            tracking_src.replace("model = S_g * w + b_g;", "model = S_g * w + bogus;"),
            "bogus",
        ),
        (
            "unknown_function.est",
            tracking_src.replace("omega(w)", "omegaa(w)"),
            "omegaa",
        ),
        (
            "missing_semicolon.est",
            "estimator x;\nprecision f64;\nperiod Te = 0.04;\nstate r: vec3 { init_var = 1.0 }\n"
                .to_owned(),
            "1.0",
        ),
    ];
    let dir = temp_dir("malformed");
    for (file, source, token) in cases {
        assert!(source.contains(token), "{file}: the mutation did not apply");
        let path = dir.join(file);
        std::fs::write(&path, &source).expect("write spec");
        let out = estc(&["check", path_str(&path)]);
        assert_eq!(out.status.code(), Some(1), "{file}: {}", stdout(&out));
        let (line, col) = location(&source, token);
        let want = format!("{}:{line}:{col}", path.display());
        assert!(
            stderr(&out).contains(&want),
            "{file}: no `{want}` in\n{}",
            stderr(&out)
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn check_of_a_missing_file_fails() {
    let out = estc(&["check", "/nonexistent/nothing.est"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(!stderr(&out).is_empty());
}

#[test]
fn jacobian_prints_f_blocks_and_every_h() {
    let out = estc(&["jacobian", path_str(&tracking())]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = stdout(&out);
    // The coupling blocks of the tracking process: r⁺ = r + Te v, q⁺ = q + Te/2 Ω(w) q.
    for block in ["r ← v", "q ← w", "v ← a", "q ← q"] {
        assert!(text.contains(block), "no F block `{block}` in\n{text}");
    }
    // Blocks the process does not couple are not printed.
    assert!(!text.contains("r ← q"), "{text}");
    for m in &load(&tracking()).measurements {
        let header = format!("H of {} ", m.name);
        assert!(text.contains(&header), "no `{header}` in\n{text}");
    }
}

#[test]
fn gen_output_parses_as_rust_for_every_spec_and_option() {
    for path in spec_files() {
        for extra in [
            &[][..],
            &["--precision", "f32"][..],
            &["--rank-one", "looped"][..],
        ] {
            let mut args = vec!["gen", path_str(&path)];
            args.extend_from_slice(extra);
            let out = estc(&args);
            assert_eq!(out.status.code(), Some(0), "{args:?}: {}", stderr(&out));
            let text = stdout(&out);
            if let Err(e) = syn::parse_file(&text) {
                panic!("{args:?}: output does not parse: {e}");
            }
        }
    }
}

/// What `estc gen FILE` prints, from the library: the spec's precision, the default
/// rank-one style, the file name as source name.
fn library_text(path: &Path) -> String {
    let spec = load(path);
    let source_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    rust_module(&spec, spec.precision, &source_name, RankOneStyle::DEFAULT).expect("emits")
}

#[test]
fn gen_is_deterministic_and_equals_the_library() {
    let dir = temp_dir("gen");
    for path in spec_files() {
        let first = estc(&["gen", path_str(&path)]);
        let second = estc(&["gen", path_str(&path)]);
        assert_eq!(first.status.code(), Some(0), "{}", stderr(&first));
        assert!(
            first.stdout == second.stdout,
            "{}: two runs differ",
            path.display()
        );
        assert!(
            stdout(&first) == library_text(&path),
            "{}: estc gen differs from the library's emitter",
            path.display()
        );
        let file = dir.join("out.rs");
        let out = estc(&["gen", path_str(&path), "-o", path_str(&file)]);
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        assert!(out.stdout.is_empty(), "-o prints nothing");
        let written = std::fs::read(&file).expect("written");
        assert!(written == first.stdout, "{}: -o differs", path.display());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn gen_precision_override_changes_the_scalar() {
    let out = estc(&["gen", path_str(&tracking()), "--precision", "f32"]);
    let text = stdout(&out);
    assert!(text.contains("pub type Scalar = f32;"), "f32 scalar");
    let spec = load(&tracking());
    assert_eq!(spec.precision, Precision::F64);
    assert!(stdout(&estc(&["gen", path_str(&tracking())])).contains("pub type Scalar = f64;"));
}

#[test]
fn ops_prints_a_line_per_generated_function() {
    for path in spec_files() {
        let spec = load(&path);
        let out = estc(&["ops", path_str(&path)]);
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        let text = stdout(&out);
        let first_words: Vec<&str> = text
            .lines()
            .filter_map(|l| l.split_whitespace().next())
            .collect();
        let mut functions = vec!["predict".to_owned()];
        for m in &spec.measurements {
            for row in &m.rows {
                // A scalar measurement's one row is named after it.
                functions.push(match row.as_str() {
                    "" => format!("update_{}", m.name),
                    _ => format!("update_{}_{row}", m.name),
                });
            }
        }
        for f in &functions {
            let n = first_words.iter().filter(|w| *w == f).count();
            assert_eq!(n, 1, "{}: {n} lines for `{f}` in\n{text}", path.display());
        }
    }
}

/// `gen -o OUT --check`: 0 and silent when OUT is what the options generate now, also when
/// `estc_build` wrote it (one pipeline); 1 with the summary otherwise; OUT never written.
/// The build API's check mode agrees, and the command it suggests refreshes the file.
#[test]
fn gen_check_passes_fresh_output_and_reports_stale_output() {
    let dir = temp_dir("gen_check");
    let spec = tracking();
    let out = dir.join("tracking.rs");
    // (estc gen options, the same options through the build API)
    let cases: [(&[&str], estc_build::Config); 3] = [
        (&[], estc_build::Config::new()),
        (
            &[
                "--precision",
                "f32",
                "--rank-one",
                "looped",
                "--fix",
                "S_g,beta_a",
            ],
            estc_build::Config::new()
                .precision(estc_build::Precision::F32)
                .rank_one(estc_build::RankOne::Looped)
                .fix(["S_g", "beta_a"]),
        ),
        (
            &["--predict", "staged"],
            estc_build::Config::new().predict(estc_build::Predict::Staged),
        ),
    ];
    for (options, config) in cases {
        let check = || {
            let mut args = vec!["gen", path_str(&spec), "-o", path_str(&out), "--check"];
            args.extend_from_slice(options);
            estc(&args)
        };
        let config = config.out_dir(&dir);
        config.compile(&[&spec]).expect("the build API compiles");
        let fresh = std::fs::read_to_string(&out).expect("written by estc_build");
        let passed = check();
        assert_eq!(
            passed.status.code(),
            Some(0),
            "{options:?}: {}",
            stderr(&passed)
        );
        assert!(
            passed.stdout.is_empty() && passed.stderr.is_empty(),
            "{options:?}"
        );

        let (line, _) = location(&fresh, "pub const N_COV");
        let stale = fresh.replacen("pub const N_COV", "pub const N_COV_OLD", 1);
        std::fs::write(&out, &stale).expect("edit");
        let failed = check();
        assert_eq!(
            failed.status.code(),
            Some(1),
            "{options:?}: a stale module passed"
        );
        let n = fresh.lines().count();
        for part in [
            format!(
                "tracking.rs` is stale: {n} lines, the spec generates {n}; line {line} differs"
            ),
            "- pub const N_COV_OLD".to_owned(),
        ] {
            assert!(
                stderr(&failed).contains(&part),
                "{options:?}: no `{part}` in\n{}",
                stderr(&failed)
            );
        }
        assert_eq!(
            std::fs::read_to_string(&out).expect("out"),
            stale,
            "--check wrote"
        );
        // The build API's check fails too, naming the `estc gen` command that refreshes it.
        let config = config.out_dir(&dir).check(true);
        let message = config.compile(&[&spec]).expect_err("stale").to_string();
        let command = message
            .lines()
            .find_map(|l| l.trim().strip_prefix("regenerate it: estc "))
            .unwrap_or_else(|| panic!("{options:?}: no command in\n{message}"));
        let run = estc(&command.split(' ').collect::<Vec<_>>());
        assert_eq!(run.status.code(), Some(0), "{command}: {}", stderr(&run));
        assert_eq!(
            std::fs::read_to_string(&out).expect("out"),
            fresh,
            "{command}"
        );
        config.compile(&[&spec]).expect("fresh after the command");
    }
    // Options other than the file's (f64, staged) make it stale too.
    let other = estc(&[
        "gen",
        path_str(&spec),
        "-o",
        path_str(&out),
        "--check",
        "--precision",
        "f32",
    ]);
    assert_eq!(other.status.code(), Some(1), "{}", stderr(&other));
    let _ = std::fs::remove_dir_all(&dir);
}
