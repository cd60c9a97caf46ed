//! Writes `spec_tables.rs` into `OUT_DIR`: for every spec of `estimator-spec/specs/` (the
//! ones `generated` compiles), its source text and the layout of its state blocks,
//! measurements and inputs. (The `Params` fields by name come from the generated code
//! itself: `Params::FIELDS`, `Params::field`, `Params::field_mut`.)

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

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
    let mut out = String::new();
    for file in &files {
        println!("cargo:rerun-if-changed={}", file.display());
        out.push_str(&module(file));
    }
    let dest = PathBuf::from(std::env::var("OUT_DIR").expect("OUT_DIR")).join("spec_tables.rs");
    std::fs::write(dest, out).expect("write spec_tables.rs");
}

fn module(file: &Path) -> String {
    let spec = estimator_spec::load_file(file)
        .unwrap_or_else(|d| panic!("{}:\n{}", file.display(), d.render(false)));
    let name = &spec.name;
    let table = |items: Vec<(String, usize)>| {
        let mut s = String::from("&[");
        let mut offset = 0;
        for (n, len) in items {
            let _ = write!(s, "({n:?}, {offset}, {len}), ");
            offset += len;
        }
        s.push(']');
        s
    };
    let blocks = table(
        spec.states
            .iter()
            .map(|s| (s.name.clone(), s.len()))
            .collect(),
    );
    let meas = table(
        spec.measurements
            .iter()
            .map(|m| (m.name.clone(), m.ty.len()))
            .collect(),
    );
    let inputs = table(
        spec.inputs
            .iter()
            .map(|i| (i.name.clone(), i.ty.len()))
            .collect(),
    );
    format!(
        r#"
pub mod {name} {{
    pub const SOURCE: &str = include_str!({path:?});
    pub const BLOCKS: &[(&str, usize, usize)] = {blocks};
    pub const MEASUREMENTS: &[(&str, usize, usize)] = {meas};
    pub const INPUTS: &[(&str, usize, usize)] = {inputs};
}}
"#,
        path = file
            .canonicalize()
            .unwrap_or_else(|_| file.to_path_buf())
            .display()
            .to_string(),
    )
}
