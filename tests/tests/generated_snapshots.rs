//! The generated module of every spec of `estimator-spec/specs/`, f64 and f32, as insta
//! snapshots: any change of the emitted code shows up as a reviewed diff (with `CI=true`
//! a changed snapshot fails). The text is produced exactly as `generated/build.rs` does
//! (`LoweredFilter::new`, `emit_rust` with source name `estimator-spec/specs/<file>` and
//! the default rank-one style), and generation is checked to be deterministic.

use std::path::Path;

use codegen::emit::rust_module;
use codegen::lower::program::RankOneStyle;
use estimator_spec::model::{Estimator, Precision};
use estimator_tests::harness::cases::spec_files;

fn file_name(path: &Path) -> String {
    path.file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
}

fn load(path: &Path) -> Estimator {
    estimator_spec::load_file(path)
        .unwrap_or_else(|d| panic!("{} does not check:\n{}", path.display(), d.render(false)))
}

/// The module text `generated/build.rs` writes for `spec` in `precision`, from a fresh
/// lowering.
fn generate(spec: &Estimator, path: &Path, precision: Precision) -> String {
    let source_name = format!("estimator-spec/specs/{}", file_name(path));
    rust_module(spec, precision, &source_name, RankOneStyle::DEFAULT).expect("emits")
}

fn specs() -> Vec<(std::path::PathBuf, Estimator)> {
    let files = spec_files().unwrap_or_else(|e| panic!("{e}"));
    assert!(!files.is_empty(), "no spec in estimator-spec/specs");
    files
        .into_iter()
        .map(|p| {
            let spec = load(&p);
            (p, spec)
        })
        .collect()
}

#[test]
fn every_generated_module_matches_its_snapshot() {
    for (path, spec) in specs() {
        for precision in [Precision::F64, Precision::F32] {
            let text = generate(&spec, &path, precision);
            assert!(
                !text.contains("internal error"),
                "{}: the emitter failed:\n{text}",
                path.display()
            );
            insta::assert_snapshot!(format!("{}_{}", spec.name, precision.as_str()), text);
        }
    }
}

#[test]
fn generation_is_deterministic() {
    for (path, spec) in specs() {
        for precision in [Precision::F64, Precision::F32] {
            let first = generate(&spec, &path, precision);
            // A fresh parse and lowering too: nothing may depend on addresses or hashing.
            let again = generate(&load(&path), &path, precision);
            assert!(
                first == again,
                "{} {}: two generations differ",
                path.display(),
                precision.as_str()
            );
        }
    }
}

/// The emitted module declares what the compiled `generated` crate has: its sizes are
/// those of the spec (a stale OUT_DIR or a build script drifting from the library would
/// show here; the byte-level comparison against `estc gen` is in codegen's tests).
#[test]
fn emitted_sizes_are_the_specs() {
    for (path, spec) in specs() {
        let text = generate(&spec, &path, Precision::F64);
        for line in [
            format!("pub const NAME: &str = \"{}\";", spec.name),
            format!("pub const N_STATES: usize = {};", spec.state_len()),
            format!("pub const N_ROWS: usize = {};", spec.row_count()),
            format!("pub const N_PARAMS: usize = {};", spec.param_len()),
            format!("pub const N_INPUTS: usize = {};", spec.input_len()),
        ] {
            assert!(
                text.lines().any(|l| l == line),
                "{}: no line `{line}`",
                path.display()
            );
        }
    }
}

macro_rules! compiled_matches_library {
    ($name:ident) => {
        /// The compiled module's covariance layout is the one the library emits now.
        #[test]
        fn $name() {
            let (path, spec) = specs()
                .into_iter()
                .find(|(_, s)| s.name == stringify!($name))
                .unwrap_or_else(|| panic!("no spec {}", stringify!($name)));
            let text = generate(&spec, &path, Precision::F64);
            let consts = |name: &str| -> Vec<usize> {
                let start = text
                    .find(&format!("pub const {name}: [usize; N_COV] = ["))
                    .unwrap_or_else(|| panic!("no {name}"));
                let body = &text[start..];
                let open = body.find("= [").map_or(0, |i| i + 3);
                let close = body.find("];").unwrap_or(body.len());
                body[open..close]
                    .split(',')
                    .map(|s| s.trim().trim_end_matches("usize"))
                    .filter(|s| !s.is_empty())
                    .map(|s| s.parse().unwrap_or_else(|e| panic!("{s}: {e}")))
                    .collect()
            };
            assert_eq!(consts("COV_ROW"), generated::f64::$name::COV_ROW.to_vec());
            assert_eq!(consts("COV_COL"), generated::f64::$name::COV_COL.to_vec());
            assert_eq!(consts("COV_ROW"), generated::f32::$name::COV_ROW.to_vec());
        }
    };
}

mod compiled {
    use super::*;
    generated::for_each_filter!(compiled_matches_library);
}
