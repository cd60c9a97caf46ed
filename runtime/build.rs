//! Writes `spec_tables.rs` into `OUT_DIR`: for every spec of `estimator-spec/specs/` (the
//! ones `generated` compiles), its source text, the layout of its state blocks, measurements
//! and inputs, and by-name accessors of the generated `Params` fields (`g0`, `q_<block>`,
//! `r_<measurement>`, `gate_<measurement>`), which the generated code has no generic way
//! to reach.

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
    let mut fields: Vec<(String, usize)> = spec
        .params
        .iter()
        .map(|p| (p.name.clone(), p.ty.len()))
        .collect();
    for s in &spec.states {
        if s.noise.is_some() {
            fields.push((format!("q_{}", s.name), s.len()));
        }
    }
    for m in &spec.measurements {
        fields.push((format!("r_{}", m.name), m.ty.len()));
        fields.push((format!("gate_{}", m.name), 1));
    }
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
    let mut arms_mut = String::new();
    let mut arms = String::new();
    for (f, _) in &fields {
        let (m, r) = if is_scalar(&spec, f) || f.starts_with("gate_") {
            (
                format!("core::slice::from_mut(&mut p.{f})"),
                format!("core::slice::from_ref(&p.{f})"),
            )
        } else {
            (format!("&mut p.{f}[..]"), format!("&p.{f}[..]"))
        };
        let _ = writeln!(arms_mut, "            {f:?} => Some({m}),");
        let _ = writeln!(arms, "            {f:?} => Some({r}),");
    }
    let field_names: Vec<String> = fields.iter().map(|(f, _)| format!("{f:?}")).collect();
    format!(
        r#"
pub mod {name} {{
    use generated::f64::{name}::Params;
    pub const SOURCE: &str = include_str!({path:?});
    pub const BLOCKS: &[(&str, usize, usize)] = {blocks};
    pub const MEASUREMENTS: &[(&str, usize, usize)] = {meas};
    pub const INPUTS: &[(&str, usize, usize)] = {inputs};
    pub const FIELDS: &[&str] = &[{field_names}];
    #[allow(clippy::too_many_lines)]
    pub fn field_mut<'a>(p: &'a mut Params, name: &str) -> Option<&'a mut [f64]> {{
        match name {{
{arms_mut}            _ => None,
        }}
    }}
    #[allow(clippy::too_many_lines)]
    pub fn field<'a>(p: &'a Params, name: &str) -> Option<&'a [f64]> {{
        match name {{
{arms}            _ => None,
        }}
    }}
}}
"#,
        path = file
            .canonicalize()
            .unwrap_or_else(|_| file.to_path_buf())
            .display()
            .to_string(),
        field_names = field_names.join(", "),
    )
}

/// Whether `field` is a spec parameter of scalar type (a bare `Scalar` field).
fn is_scalar(spec: &estimator_spec::model::Estimator, field: &str) -> bool {
    spec.params
        .iter()
        .any(|p| p.name == field && p.ty == estimator_spec::model::Type::Scalar)
}
