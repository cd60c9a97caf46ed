//! Every spec the checker accepts generates a module that compiles: the accepted specs
//! of the front end's corpus of nasty inputs (`estimator-spec/tests/corpus/`, among them
//! the `valid_*` specs at the edges of the checker's rules: names that look generated but
//! are not, powers and constants just inside the limits, CR line ends) are generated in
//! their precision and type-checked by `rustc --emit=metadata` against the
//! `estimator-core` this test was built with (the one crate a generated module uses).

use std::path::{Path, PathBuf};
use std::process::Command;

use codegen::emit::rust_module;
use codegen::lower::program::RankOneStyle;

fn generate(name: &str, source: &str) -> Result<String, String> {
    let spec = estimator_spec::parse_str(name, source).map_err(|d| d.render(false))?;
    rust_module(&spec, spec.precision, name, RankOneStyle::DEFAULT).map_err(|e| e.to_string())
}

/// The directory of this test's dependencies, and the newest `estimator-core` rlib in it.
fn core_crate() -> Result<(PathBuf, PathBuf), String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let deps = exe.parent().ok_or("no deps directory")?.to_path_buf();
    let newest = std::fs::read_dir(&deps)
        .map_err(|e| e.to_string())?
        .filter_map(Result::ok)
        .filter(|e| {
            let n = e.file_name().to_string_lossy().into_owned();
            n.starts_with("libestimator_core-") && n.ends_with(".rlib")
        })
        .max_by_key(|e| e.metadata().and_then(|m| m.modified()).ok())
        .ok_or("no estimator-core rlib next to the test")?;
    Ok((deps, newest.path()))
}

/// Type-checks `module` as the generated crate includes it; `Err` has rustc's output.
fn type_check(name: &str, module: &str) -> Result<(), String> {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("accepted_specs");
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    let file = dir.join(format!("{name}.rs"));
    let text = format!(
        "#![no_std]\n#![allow(non_snake_case, dead_code)]\npub mod filter {{\n{module}\n}}\n"
    );
    let (deps, core) = core_crate()?;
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
        .arg("-L")
        .arg(format!("dependency={}", deps.display()))
        .arg("--extern")
        .arg(format!("estimator_core={}", core.display()))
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
