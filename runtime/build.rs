//! Writes `spec_sources.rs` into `OUT_DIR`: for every spec of `estimator-spec/specs/` (the
//! ones `generated` compiles), its source text, so a spec file given to `estc run` can be
//! recognised as a built-in one and run through the compiled code.

use std::fmt::Write as _;
use std::path::PathBuf;

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("CARGO_MANIFEST_DIR"));
    let specs = manifest.join("../estimator-spec/specs");
    println!("cargo:rerun-if-changed={}", specs.display());
    let mut files: Vec<PathBuf> = std::fs::read_dir(&specs)
        .expect("estimator-spec/specs")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "est"))
        .collect();
    files.sort();
    let mut out = String::from("/// `(estimator name, source text)` of every built-in spec.\n");
    out.push_str("pub const SOURCES: &[(&str, &str)] = &[\n");
    for file in &files {
        println!("cargo:rerun-if-changed={}", file.display());
        let spec = estimator_spec::load_file(file)
            .unwrap_or_else(|d| panic!("{}:\n{}", file.display(), d.render(false)));
        let path = file.canonicalize().unwrap_or_else(|_| file.clone());
        let _ = writeln!(
            out,
            "    ({:?}, include_str!({:?})),",
            spec.name,
            path.display().to_string()
        );
    }
    out.push_str("];\n");
    let dest = PathBuf::from(std::env::var("OUT_DIR").expect("OUT_DIR")).join("spec_sources.rs");
    std::fs::write(dest, out).expect("write spec_sources.rs");
}
