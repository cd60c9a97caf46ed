//! `estc gen FILE --lang c -o DIR` end to end: the two files it writes are the library's
//! `emit_c` output byte for byte, the precision option reaches them, a missing directory
//! is created, it refuses (exit 2, nothing written) without `-o` and when an output
//! would overwrite the spec, and `--check` compares both files, writing nothing.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use codegen::emit::{emit_c, COptions};
use codegen::lower::program::{self, RankOneStyle};
use codegen::lower::LoweredFilter;
use estimator_spec::model::Precision;

fn spec(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../estimator-spec/specs/{name}.est"))
}

fn estc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_estc"))
        .args(args)
        .output()
        .expect("estc runs")
}

fn path_str(p: &Path) -> &str {
    p.to_str().expect("UTF-8 path")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A fresh directory for this test's files.
fn temp_dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("estc_gen_c_{}_{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// What `estc gen FILE --lang c` writes, from the library (default options).
fn library(path: &Path, precision: Option<Precision>) -> (String, String) {
    let spec = estimator_spec::load_file(path).expect("valid spec");
    let lf = LoweredFilter::new(&spec);
    let ir = program::build(&lf, RankOneStyle::DEFAULT);
    let options = COptions {
        precision: precision.unwrap_or(spec.precision),
        source_name: path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        prefix: None,
    };
    let files = emit_c(&lf, &ir, &options).expect("emits");
    (files.header, files.source)
}

#[test]
fn gen_lang_c_writes_the_librarys_header_and_source() {
    let dir = temp_dir("writes");
    for (name, precision, flag) in [
        ("tracking", None, None),
        ("tracking", Some(Precision::F32), Some("f32")),
        ("localisation", None, None),
    ] {
        let out_dir = dir.join(format!("{name}-{}", flag.unwrap_or("spec")));
        let path = spec(name);
        let mut args = vec![
            "gen",
            path_str(&path),
            "--lang",
            "c",
            "-o",
            path_str(&out_dir),
        ];
        if let Some(p) = flag {
            args.extend(["--precision", p]);
        }
        let out = estc(&args);
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        assert!(out.stdout.is_empty(), "-o prints nothing on stdout");
        let (header, source) = library(&path, precision);
        let read = |f: &str| std::fs::read_to_string(out_dir.join(f)).expect("written");
        assert!(read(&format!("{name}.h")) == header, "{name}.h");
        assert!(read(&format!("{name}.c")) == source, "{name}.c");
        let scalar = match precision {
            Some(Precision::F32) => format!("typedef float {name}_scalar;"),
            _ => format!("typedef double {name}_scalar;"),
        };
        assert!(header.contains(&scalar), "{scalar}");
        // Nothing else in the directory (no temporary file left behind).
        assert_eq!(std::fs::read_dir(&out_dir).expect("dir").count(), 2);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn gen_lang_c_needs_an_output_directory() {
    let out = estc(&["gen", path_str(&spec("tracking")), "--lang", "c"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("-o DIR"), "{}", stderr(&out));
    assert!(out.stdout.is_empty());
}

#[test]
fn gen_lang_c_never_overwrites_the_spec() {
    let dir = temp_dir("own");
    // A spec file named like one of the outputs: `tracking.c`, in the output directory.
    let text = std::fs::read_to_string(spec("tracking")).expect("spec");
    let own = dir.join("tracking.c");
    std::fs::write(&own, &text).expect("copy");
    let out = estc(&["gen", path_str(&own), "--lang", "c", "-o", path_str(&dir)]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("refusing to overwrite"),
        "{}",
        stderr(&out)
    );
    assert_eq!(std::fs::read_to_string(&own).expect("kept"), text);
    assert!(!dir.join("tracking.h").exists(), "nothing written");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--check` with `--lang c`: 0 on the files just written, 1 naming each stale or missing
/// file, and nothing written either way.
#[test]
fn gen_lang_c_check_reports_stale_and_missing_files() {
    let dir = temp_dir("check");
    let path = spec("tracking");
    let gen = |extra: &[&str]| {
        let mut args = vec!["gen", path_str(&path), "--lang", "c", "-o", path_str(&dir)];
        args.extend(extra);
        estc(&args)
    };
    let missing = gen(&["--check"]);
    assert_eq!(missing.status.code(), Some(1), "{}", stderr(&missing));
    assert!(stderr(&missing).contains("tracking.h` does not exist"));
    assert!(stderr(&missing).contains("tracking.c` does not exist"));
    assert_eq!(
        std::fs::read_dir(&dir).expect("dir").count(),
        0,
        "nothing written"
    );

    assert_eq!(gen(&[]).status.code(), Some(0));
    let fresh = gen(&["--check"]);
    assert_eq!(fresh.status.code(), Some(0), "{}", stderr(&fresh));

    let source = dir.join("tracking.c");
    let text = std::fs::read_to_string(&source).expect("written");
    let stale_text = text.replacen("tracking_predict", "tracking_predict_old", 1);
    std::fs::write(&source, &stale_text).expect("edit");
    let stale = gen(&["--check"]);
    assert_eq!(stale.status.code(), Some(1));
    assert!(
        stderr(&stale).contains("tracking.c` is stale"),
        "{}",
        stderr(&stale)
    );
    assert!(
        !stderr(&stale).contains("tracking.h`"),
        "the header is fresh"
    );
    assert_eq!(std::fs::read_to_string(&source).expect("kept"), stale_text);
    let _ = std::fs::remove_dir_all(&dir);
}
