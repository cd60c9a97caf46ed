//! `estc_build::Config` called in process, into temporary directories: what it writes
//! (one file per estimator, only when changed), what each option changes in the module,
//! check mode on fresh, stale and missing files, the C target (`Lang::C`), and every
//! failure's message.

use std::path::{Path, PathBuf};
use std::time::SystemTime;

use estc_build::{Config, Lang, Precision, Predict, RankOne};

fn specs_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../estimator-spec/specs")
}

fn tracking() -> PathBuf {
    specs_dir().join("tracking.est")
}

/// A fresh, empty directory for one test.
fn temp_dir(test: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("estc_build_config_{}_{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn modified(path: &Path) -> SystemTime {
    std::fs::metadata(path)
        .and_then(|m| m.modified())
        .expect("mtime")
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
fn each_spec_is_written_to_its_estimator_name() {
    let dir = temp_dir("names");
    let specs = [tracking(), specs_dir().join("orientation.est")];
    Config::new()
        .out_dir(&dir)
        .compile(&specs)
        .expect("compiles");
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .expect("out dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(files, ["orientation.rs", "tracking.rs"]);
    let text = read(&dir.join("tracking.rs"));
    assert!(
        text.contains("pub const NAME: &str = \"tracking\";"),
        "{text:.300}"
    );
    assert!(
        text.contains("from `tracking.est`"),
        "the header names the spec file"
    );
}

#[test]
fn the_module_is_rewritten_only_when_it_changes() {
    let dir = temp_dir("rewrite");
    let out = dir.join("tracking.rs");
    Config::new()
        .out_dir(&dir)
        .compile(&[tracking()])
        .expect("compiles");
    let first = modified(&out);
    std::thread::sleep(std::time::Duration::from_millis(50));
    Config::new()
        .out_dir(&dir)
        .compile(&[tracking()])
        .expect("compiles");
    assert_eq!(modified(&out), first, "an unchanged module was rewritten");
    let fresh = read(&out);
    std::fs::write(&out, "// edited\n").expect("edit");
    Config::new()
        .out_dir(&dir)
        .compile(&[tracking()])
        .expect("compiles");
    assert_eq!(read(&out), fresh, "an edited module is regenerated");
}

/// What each option changes in the printed module, checked on the text itself.
#[test]
fn each_option_reaches_the_module() {
    // (option, text the module must contain, text it must not contain)
    type Case = (
        &'static str,
        fn(Config) -> Config,
        &'static str,
        &'static str,
    );
    const UNROLLED: &str = "self.cov.p[0] -= ";
    let cases: [Case; 6] = [
        ("default", |c| c, UNROLLED, "pub type Scalar = f32;"),
        (
            "f32",
            |c| c.precision(Precision::F32),
            "pub type Scalar = f32;",
            "pub type Scalar = f64;",
        ),
        (
            "looped",
            |c| c.rank_one(RankOne::Looped),
            "correct_masked(",
            UNROLLED,
        ),
        (
            "size first",
            Config::size_first,
            "correct_masked(",
            UNROLLED,
        ),
        ("fix", |c| c.fix(["S_g", "S_a"]), "pub beta_a:", "pub S_g:"),
        (
            "fix twice",
            |c| c.fix(["S_g"]).fix(["S_a"]),
            "pub beta_a:",
            "pub S_a:",
        ),
    ];
    let dir = temp_dir("options");
    for (name, option, has, lacks) in cases {
        option(Config::new().out_dir(&dir))
            .compile(&[tracking()])
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let text = read(&dir.join("tracking.rs"));
        assert!(text.contains(has), "{name}: no `{has}`");
        assert!(!text.contains(lacks), "{name}: `{lacks}` is there");
    }
    Config::new()
        .out_dir(&dir)
        .compile(&[tracking()])
        .expect("compiles");
    let default = read(&dir.join("tracking.rs"));
    assert!(default.contains("pub S_g:") && default.contains("pub S_a:"));
    // Each predict strategy is a different `predict` body; the cheapest is one of them.
    let mut bodies = Vec::new();
    for strategy in [Predict::Chained, Predict::Staged, Predict::Expanded] {
        Config::new()
            .out_dir(&dir)
            .predict(strategy)
            .compile(&[tracking()])
            .unwrap_or_else(|e| panic!("{strategy:?}: {e}"));
        bodies.push(read(&dir.join("tracking.rs")));
    }
    assert!(bodies[0] != bodies[1] && bodies[1] != bodies[2] && bodies[0] != bodies[2]);
    assert!(
        bodies.contains(&default),
        "the cheapest strategy is one of the three"
    );
}

#[test]
fn check_mode_passes_fresh_files_and_reports_stale_and_missing_ones() {
    let dir = temp_dir("check");
    let out = dir.join("tracking.rs");
    let config = Config::new().precision(Precision::F32).out_dir(&dir);
    let missing = config.clone().check(true).compile(&[tracking()]);
    let message = missing.expect_err("missing").to_string();
    assert!(message.contains("tracking.rs` does not exist"), "{message}");
    assert!(!out.exists(), "check mode wrote the module");

    config.compile(&[tracking()]).expect("writes");
    let fresh = read(&out);
    config
        .clone()
        .check(true)
        .compile(&[tracking()])
        .expect("fresh passes");

    let (line, _) = location(&fresh, "pub const N_STATES");
    let stale = fresh.replace("pub const N_STATES", "pub const N_STATES_OLD");
    std::fs::write(&out, &stale).expect("edit");
    let message = config
        .clone()
        .check(true)
        .compile(&[tracking()])
        .expect_err("stale")
        .to_string();
    for part in [
        "tracking.rs` is stale: ".to_owned(),
        format!("line {line} differs"),
        "- pub const N_STATES_OLD".to_owned(),
        "+ pub const N_STATES".to_owned(),
        "regenerate it: estc gen ".to_owned(),
        " --precision f32 -o ".to_owned(),
    ] {
        assert!(message.contains(&part), "no `{part}` in\n{message}");
    }
    assert_eq!(read(&out), stale, "check mode rewrote a stale module");
}

#[test]
fn a_spec_error_is_the_located_diagnostic_of_every_broken_spec() {
    let dir = temp_dir("broken");
    let source = read(&tracking());
    let broken = [
        (
            "bogus.est",
            source.replace("model = S_g * w + b_g;", "model = S_g * w + bogus;"),
            "bogus",
            "unknown name `bogus`",
        ),
        (
            "omega.est",
            source.replace("omega(w)", "omegaa(w)"),
            "omegaa",
            "omegaa",
        ),
    ];
    let mut specs = Vec::new();
    for (file, text, _, _) in &broken {
        std::fs::write(dir.join(file), text).expect("write spec");
        specs.push(dir.join(file));
    }
    let error = Config::new()
        .out_dir(dir.join("out"))
        .compile(&specs)
        .expect_err("broken");
    let message = format!("{error:?}");
    assert_eq!(message, error.to_string(), "Debug is the Display text");
    assert_eq!(error.failures().len(), 2, "{message}");
    for ((file, text, token, what), failure) in broken.iter().zip(error.failures()) {
        let (line, col) = location(text, token);
        let path = dir.join(file);
        let at = format!("{}:{line}:{col}", path.display());
        assert!(failure.contains(&at), "{file}: no `{at}` in\n{failure}");
        assert!(failure.contains(what), "{file}: no `{what}` in\n{failure}");
        assert!(failure.starts_with(&format!("could not compile `{}`", path.display())));
    }
    assert!(!dir.join("out").exists(), "nothing written");
}

#[test]
fn other_failures_name_their_cause() {
    let dir = temp_dir("failures");
    let copy = dir.join("copy.est");
    std::fs::copy(tracking(), &copy).expect("copy");
    let out = dir.join("out");
    // (what, the build, a part of its message)
    let cases: [(&str, Result<(), estc_build::Error>, &str); 4] = [
        (
            "unknown fixed parameter",
            Config::new()
                .out_dir(&out)
                .fix(["nope"])
                .compile(&[tracking()]),
            "`nope` is not a parameter of `tracking` (parameters: g0, m_ned, S_g, S_a, beta_a)",
        ),
        (
            "two specs of one estimator",
            Config::new()
                .out_dir(&out)
                .compile(&[tracking(), copy.clone()]),
            "both declare `estimator tracking;`",
        ),
        (
            "a missing spec",
            Config::new().out_dir(&out).compile(&[dir.join("none.est")]),
            "none.est",
        ),
        (
            "no OUT_DIR outside a build script",
            estc_build::compile(&[tracking()]),
            "OUT_DIR is not set",
        ),
    ];
    for (what, result, part) in cases {
        let message = result.expect_err(what).to_string();
        assert!(message.contains(part), "{what}: no `{part}` in\n{message}");
    }
}

/// `Lang::C`: the header and source `estc gen --lang c` writes (the library's
/// `generate_c`, byte for byte, options included), each rewritten only when it changes,
/// and check mode over both files.
#[test]
fn the_c_target_writes_and_checks_the_header_and_the_source() {
    let dir = temp_dir("c");
    let config = Config::new()
        .lang(Lang::C)
        .precision(Precision::F32)
        .out_dir(&dir);
    config.compile(&[tracking()]).expect("compiles");
    let model = estimator_spec::load_file(&tracking()).expect("the spec checks");
    let options = codegen::emit::GenOptions {
        precision: Some(estimator_spec::model::Precision::F32),
        ..Default::default()
    };
    let want = codegen::emit::generate_c(&model, "tracking.est", &options).expect("emits");
    let (h, c) = (dir.join("tracking.h"), dir.join("tracking.c"));
    assert_eq!(read(&h), want.header);
    assert_eq!(read(&c), want.source);
    assert!(want.header.contains("typedef float tracking_scalar;"));
    assert!(!dir.join("tracking.rs").exists(), "no Rust module");

    let first = (modified(&h), modified(&c));
    std::thread::sleep(std::time::Duration::from_millis(50));
    config.compile(&[tracking()]).expect("compiles");
    assert_eq!(
        (modified(&h), modified(&c)),
        first,
        "unchanged files rewritten"
    );
    config
        .clone()
        .check(true)
        .compile(&[tracking()])
        .expect("fresh");

    std::fs::write(&c, want.source.replace("tracking_predict", "old_predict")).expect("edit");
    std::fs::remove_file(&h).expect("remove");
    let message = config
        .clone()
        .check(true)
        .compile(&[tracking()])
        .expect_err("stale")
        .to_string();
    for part in [
        "tracking.h` does not exist",
        "tracking.c` is stale: ",
        "regenerate it: estc gen ",
        " --lang c --precision f32 -o ",
    ] {
        assert!(message.contains(part), "no `{part}` in\n{message}");
    }
    assert!(!h.exists(), "check mode wrote the header");
}

/// A spec error through the C target is the same located diagnostic.
#[test]
fn the_c_target_reports_spec_errors_located() {
    let dir = temp_dir("c_broken");
    let source = read(&tracking());
    let text = source.replace("model = S_g * w + b_g;", "model = S_g * w + bogus;");
    let spec = dir.join("bogus.est");
    std::fs::write(&spec, &text).expect("write spec");
    let error = Config::new()
        .lang(Lang::C)
        .out_dir(dir.join("out"))
        .compile(&[&spec])
        .expect_err("broken");
    let (line, col) = location(&text, "bogus");
    let at = format!("{}:{line}:{col}", spec.display());
    let message = error.to_string();
    assert!(message.contains(&at), "no `{at}` in\n{message}");
    assert!(message.contains("unknown name `bogus`"), "{message}");
    assert!(!dir.join("out").exists(), "nothing written");
}
