//! The build API as a user meets it: a small crate written to a temporary directory, whose
//! `build.rs` compiles a copy of `tracking.est` with `estc-build` (by path) and whose
//! `main` includes the module with `estimator_core::include_filter!` and runs it. Built
//! with `cargo` itself, offline, in a target directory every run of this test shares
//! (`target/tmp/estc-build-crates/target`: after the first run only the crate rebuilds).
//!
//! One test, four cargo invocations in sequence: the crate runs and computes the IR
//! interpreter's bits; a second build does nothing; a stale committed module fails the
//! build with the summary; a broken spec fails it with the located diagnostic.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::SystemTime;

use codegen::emit::GenOptions;
use codegen::interp::Interpreter;
use codegen::lower::program::{self, RankOneStyle};
use codegen::lower::{LowerOptions, LoweredFilter};
use estimator_core::{Filter, Scalar};
use estimator_spec::model::{Estimator, Precision};

/// The parameters the committed f32 copy fixes at generation time.
const FIXED: [&str; 3] = ["S_g", "S_a", "beta_a"];

const BUILD_RS: &str = r#"fn main() -> Result<(), estc_build::Error> {
    // The filter `main` runs, into OUT_DIR with every option at its default.
    estc_build::compile(&["filters/tracking.est"])?;
    // A committed f32 copy for firmware: checked against the spec, never written here.
    estc_build::Config::new()
        .precision(estc_build::Precision::F32)
        .fix(["S_g", "S_a", "beta_a"])
        .rank_one(estc_build::RankOne::Looped)
        .predict(estc_build::Predict::Cheapest)
        .out_dir("src/generated")
        .check(true)
        .compile(&["filters/tracking.est"])
}
"#;

const MAIN_RS: &str = r#"#![deny(warnings)]

estimator_core::include_filter!(
    /// The tracking filter, generated into OUT_DIR.
    pub mod tracking
);

/// The committed copy (f32, fixed gains, looped correction).
#[allow(dead_code, non_snake_case)]
#[path = "generated/tracking.rs"]
mod tracking_f32;

fn main() {
    let mut filter = tracking::Filter::new();
    filter.predict(0.04, &tracking::Inputs::default());
    match filter.update_gyro_x(0.01) {
        Ok(i) => println!("f64 {:?} {:?} {:?}", i.nu, i.s, filter.state.w()[0]),
        Err(reason) => println!("f64 rejected {reason:?}"),
    }
    let mut small = tracking_f32::Filter::new();
    small.predict(0.04, &tracking_f32::Inputs::default());
    match small.update_gyro_x(0.01) {
        Ok(i) => println!("f32 {:?} {:?} {:?}", i.nu, i.s, small.state.w()[0]),
        Err(reason) => println!("f32 rejected {reason:?}"),
    }
}
"#;

fn workspace() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    dir.canonicalize().expect("workspace directory")
}

/// Where the crate and its target directory live (shared by every run of the test).
fn root() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("estc-build-crates")
}

fn manifest() -> String {
    let ws = workspace();
    let path = |krate: &str| format!("{:?}", ws.join(krate).display().to_string());
    format!(
        "[package]\nname = \"estc-build-user\"\nversion = \"0.0.0\"\nedition = \"2021\"\n\
         publish = false\n\n# Its own workspace, not the compiler's it sits inside.\n[workspace]\n\n\
         [dependencies]\nestimator-core = {{ path = {} }}\n\n\
         [build-dependencies]\nestc-build = {{ path = {} }}\n\n\
         [profile.dev]\ndebug = false\n",
        path("estimator-core"),
        path("estc-build"),
    )
}

/// Writes `text` unless the file holds it already (unchanged files rebuild nothing).
fn put(path: &Path, text: &str) {
    if std::fs::read(path).is_ok_and(|old| old == text.as_bytes()) {
        return;
    }
    std::fs::create_dir_all(path.parent().expect("parent")).expect("directory");
    std::fs::write(path, text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
}

fn tracking_source() -> String {
    let path = workspace().join("estimator-spec/specs/tracking.est");
    std::fs::read_to_string(&path).expect("tracking.est")
}

fn load_tracking() -> Estimator {
    let source = tracking_source();
    estimator_spec::parse_str("tracking.est", &source).expect("tracking.est is valid")
}

/// The committed copy's options, as the build script sets them.
fn committed_options() -> GenOptions {
    GenOptions {
        precision: Some(Precision::F32),
        rank_one: RankOneStyle::Looped,
        lower: LowerOptions {
            fixed_params: FIXED.map(str::to_owned).to_vec(),
            ..LowerOptions::default()
        },
    }
}

/// Writes the crate: manifest, the workspace's lock file (so cargo resolves offline to the
/// versions already cached), build script, main, the spec, and the committed module.
fn write_crate(dir: &Path) -> String {
    put(&dir.join("Cargo.toml"), &manifest());
    let lock = std::fs::read_to_string(workspace().join("Cargo.lock")).expect("Cargo.lock");
    put(&dir.join("Cargo.lock"), &lock);
    put(&dir.join("build.rs"), BUILD_RS);
    put(&dir.join("src/main.rs"), MAIN_RS);
    put(&dir.join("filters/tracking.est"), &tracking_source());
    let committed = codegen::emit::generate(&load_tracking(), "tracking.est", &committed_options())
        .expect("the committed module generates");
    put(&dir.join("src/generated/tracking.rs"), &committed);
    committed
}

fn cargo(dir: &Path, args: &[&str]) -> Output {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    Command::new(cargo)
        .args(args)
        .args(["--offline", "--target-dir"])
        .arg(root().join("target"))
        .current_dir(dir)
        .env_remove("CARGO_TARGET_DIR")
        .output()
        .expect("cargo runs")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// The generated module in the crate's OUT_DIR (`target/debug/build/estc-build-user-*/out`).
fn out_dir_module() -> PathBuf {
    let build = root().join("target/debug/build");
    let found: Vec<PathBuf> = std::fs::read_dir(&build)
        .expect("build directory")
        .filter_map(Result::ok)
        .map(|e| e.path().join("out/tracking.rs"))
        .filter(|p| p.exists())
        .collect();
    assert_eq!(found.len(), 1, "one OUT_DIR module: {found:?}");
    found.into_iter().next().expect("one")
}

fn modified(path: &Path) -> SystemTime {
    std::fs::metadata(path)
        .and_then(|m| m.modified())
        .expect("mtime")
}

/// What the crate's `main` must print for one precision: predict 40 ms, fuse gyro x = 0.01,
/// by the IR interpreter (bit-identical to the compiled module by construction).
fn expected_line<S: Scalar + std::fmt::Debug>(
    label: &str,
    lower: &LowerOptions,
    style: RankOneStyle,
) -> String {
    let spec = load_tracking();
    let lowered = LoweredFilter::with_options(&spec, lower).expect("lowers");
    let ir = program::build(&lowered, style);
    let mut filter = Interpreter::<S>::new(&lowered, &ir);
    filter.predict(S::from_f64(0.04), &[]);
    let row = filter.row_index("gyro_x").expect("gyro_x row");
    let innovation = filter
        .update_row(row, S::from_f64(0.01), &[])
        .expect("gyro_x accepted");
    let w0 = filter.state()[filter.state_index("w_0").expect("w_0")];
    format!("{label} {:?} {:?} {w0:?}", innovation.nu, innovation.s)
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
fn a_user_crate_builds_runs_checks_and_reports_spec_errors() {
    let dir = root().join("user");
    let committed = write_crate(&dir);
    let committed_path = dir.join("src/generated/tracking.rs");

    // 1. It builds, and `main` computes what the interpreter computes, in both precisions.
    let run = cargo(&dir, &["run", "--quiet"]);
    let (stdout, stderr) = (text(&run.stdout), text(&run.stderr));
    assert!(run.status.success(), "cargo run failed:\n{stderr}");
    let want_f64 = expected_line::<f64>("f64", &LowerOptions::default(), RankOneStyle::DEFAULT);
    let want_f32 = expected_line::<f32>("f32", &committed_options().lower, RankOneStyle::Looped);
    assert_eq!(
        stdout.lines().collect::<Vec<_>>(),
        [want_f64, want_f32],
        "{stderr}"
    );
    assert_eq!(
        std::fs::read_to_string(&committed_path).ok().as_deref(),
        Some(committed.as_str())
    );
    let module = out_dir_module();
    let default_text =
        codegen::emit::generate(&load_tracking(), "tracking.est", &GenOptions::default())
            .expect("generates");
    assert!(
        std::fs::read_to_string(&module).expect("module") == default_text,
        "OUT_DIR module"
    );
    let written = modified(&module);

    // 2. Nothing changed: cargo neither reruns the build script nor recompiles.
    let again = cargo(&dir, &["build"]);
    let stderr = text(&again.stderr);
    assert!(again.status.success(), "{stderr}");
    assert!(
        !stderr.contains("Compiling"),
        "a no-op build recompiled:\n{stderr}"
    );

    // 3. A stale committed module fails the build with the summary; nothing is written.
    let (line, _) = location(&committed, "pub const N_ROWS");
    let stale = committed.replace("pub const N_ROWS", "pub const N_ROWS_OLD");
    put(&committed_path, &stale);
    let build = cargo(&dir, &["build"]);
    let stderr = text(&build.stderr);
    assert!(!build.status.success(), "a stale module passed the check");
    for part in [
        "tracking.rs` is stale: ".to_owned(),
        format!("line {line} differs"),
        "regenerate it: estc gen filters/tracking.est --precision f32 \
         --fix S_g,S_a,beta_a --rank-one looped -o src/generated/tracking.rs"
            .to_owned(),
    ] {
        assert!(stderr.contains(&part), "no `{part}` in\n{stderr}");
    }
    assert_eq!(
        std::fs::read_to_string(&committed_path).expect("committed"),
        stale
    );
    assert_eq!(
        modified(&module),
        written,
        "an unchanged OUT_DIR module was rewritten"
    );
    put(&committed_path, &committed);

    // 4. A broken spec fails the build with the located diagnostic, not a struct dump.
    let broken = tracking_source().replace("model = S_g * w + b_g;", "model = S_g * w + bogus;");
    put(&dir.join("filters/tracking.est"), &broken);
    let build = cargo(&dir, &["build"]);
    let stderr = text(&build.stderr);
    assert!(!build.status.success(), "a broken spec built");
    let (line, col) = location(&broken, "bogus");
    for part in [
        "could not compile `filters/tracking.est`".to_owned(),
        "error: unknown name `bogus`".to_owned(),
        format!("filters/tracking.est:{line}:{col}"),
    ] {
        assert!(stderr.contains(&part), "no `{part}` in\n{stderr}");
    }
    assert!(!stderr.contains("Error {"), "{stderr}");
}
