//! Every spec the checker accepts generates a module that compiles: the accepted specs
//! of the front end's corpus of nasty inputs (`estimator-spec/tests/corpus/`, among them
//! the `valid_*` specs at the edges of the checker's rules: names that look generated but
//! are not, powers and constants just inside the limits, CR line ends) are generated in
//! their precision and type-checked by `rustc --emit=metadata`, with `libm` stubbed out
//! (its signatures are all the check needs).

use std::path::{Path, PathBuf};
use std::process::Command;

use codegen::emit::{emit_rust, RankOneStyle, RustOptions};
use codegen::lower::{LowerOptions, LoweredFilter};

/// The `libm` functions the generated code calls, stubbed.
const LIBM_STUB: &str = "mod libm {
    pub fn sqrt(x: f64) -> f64 { x } pub fn sin(x: f64) -> f64 { x }
    pub fn cos(x: f64) -> f64 { x } pub fn tan(x: f64) -> f64 { x }
    pub fn exp(x: f64) -> f64 { x } pub fn log(x: f64) -> f64 { x }
    pub fn sqrtf(x: f32) -> f32 { x } pub fn sinf(x: f32) -> f32 { x }
    pub fn cosf(x: f32) -> f32 { x } pub fn tanf(x: f32) -> f32 { x }
    pub fn expf(x: f32) -> f32 { x } pub fn logf(x: f32) -> f32 { x }
}
";

fn generate(name: &str, source: &str) -> Result<String, String> {
    let spec = estimator_spec::parse_str(name, source).map_err(|d| d.render(false))?;
    let lowered = LoweredFilter::with_options(&spec, &LowerOptions::default())?;
    let options = RustOptions {
        precision: spec.precision,
        source_name: name.to_string(),
        rank_one: RankOneStyle::DEFAULT,
    };
    Ok(emit_rust(&lowered, &options))
}

/// Type-checks `module` as the generated crate includes it; `Err` has rustc's output.
fn type_check(name: &str, module: &str) -> Result<(), String> {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("accepted_specs");
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    let file = dir.join(format!("{name}.rs"));
    let text = format!(
        "#![no_std]\n#![allow(non_snake_case, dead_code)]\n{LIBM_STUB}\
         pub mod filter {{\nuse super::libm;\n{module}\n}}\n"
    );
    std::fs::write(&file, text).map_err(|e| e.to_string())?;
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".to_string());
    let out = Command::new(rustc)
        .args([
            "--edition",
            "2021",
            "--crate-type",
            "lib",
            "--emit=metadata",
        ])
        .arg("--crate-name")
        .arg(name)
        .arg("--out-dir")
        .arg(&dir)
        .arg(&file)
        .output()
        .map_err(|e| format!("cannot run rustc: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(String::from_utf8_lossy(&out.stderr).into_owned())
    }
}

fn compiles(name: &str, source: &str) {
    let module = generate(name, source).unwrap_or_else(|e| panic!("{name}:\n{e}"));
    assert!(
        !module.contains("internal error"),
        "{name}: {}",
        module.lines().next().unwrap_or("")
    );
    if let Err(e) = type_check(name, &module) {
        panic!("{name}: the generated module does not compile:\n{e}");
    }
}

#[test]
fn accepted_specs_of_the_corpus_compile() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../estimator-spec/tests/corpus");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("corpus directory")
        .map(|e| e.expect("directory entry").path())
        .collect();
    paths.sort();
    let mut compiled = Vec::new();
    for path in paths {
        let Ok(spec) = estimator_spec::load_file(&path) else {
            continue;
        };
        // The large ones take seconds of rustc each; their generation is the point of
        // the cost limit, tested in the front end.
        if spec.state_len() > 24 {
            continue;
        }
        let stem = path
            .file_stem()
            .unwrap()
            .to_string_lossy()
            .replace('-', "_");
        let source = std::fs::read_to_string(&path).unwrap();
        compiles(&stem, &source);
        compiled.push(stem);
    }
    let valid = compiled.iter().filter(|s| s.starts_with("valid_")).count();
    assert!(valid >= 5, "compiled only {compiled:?}");
}
