//! Prints every shipped spec (`estimator_spec::shipped`) as C99 in f64 and f32 (prefixes
//! `<name>_f64`, `<name>_f32`, so all of them link into one program; the looped rank-one
//! correction with feature `size-first`, as the `generated` crate), writes a small
//! test shim per filter (its `sizeof`, the state and covariance arrays, flat inputs), and
//! compiles them with the `cc` crate as C99 at `-O2` at most with `-ffp-contract=off -fno-fast-math`
//! (every warning of `-Wall -Wextra -Wpedantic` an error). Also writes `filters.rs`: one
//! module per filter declaring its functions and their `Api` table.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::{env, fs};

use codegen::emit::{emit_c, COptions};
use codegen::lower::program::{self, RankOneStyle};
use codegen::lower::LoweredFilter;
use estimator_spec::model::Precision;
use estimator_spec::shipped::SHIPPED;

/// The flags every file is compiled with (beyond `-std=c99` and the warnings).
const FLAGS: [&str; 2] = ["-ffp-contract=off", "-fno-fast-math"];

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let c_dir = out.join("c");
    fs::create_dir_all(&c_dir).unwrap_or_else(|e| fail(&format!("{}: {e}", c_dir.display())));
    println!("cargo:rerun-if-changed=build.rs");
    // The shipped specs are compiled into `estimator-spec` (`shipped`): when one changes,
    // that build-dependency is rebuilt and cargo reruns this script.

    let mut sources = Vec::new();
    let mut shims = String::new();
    let mut modules: Vec<(Precision, String, String)> = Vec::new();
    for shipped in SHIPPED {
        let spec = shipped.load().unwrap_or_else(|d| fail(&d.render(false)));
        let lowered = LoweredFilter::new(&spec);
        let ir = program::build(&lowered, rank_one());
        for precision in [Precision::F64, Precision::F32] {
            let prefix = format!("{}_{}", spec.name, precision.as_str());
            let options = COptions {
                precision,
                source_name: shipped.source_name(),
                prefix: Some(prefix.clone()),
            };
            let files = emit_c(&lowered, &ir, &options)
                .unwrap_or_else(|e| fail(&format!("{}: {e}", shipped.file)));
            write(&c_dir.join(files.header_name()), &files.header);
            write(&c_dir.join(files.source_name()), &files.source);
            sources.push(c_dir.join(files.source_name()));
            shims.push_str(&shim(&prefix, precision));
            modules.push((
                precision,
                spec.name.clone(),
                rust_module(&prefix, precision),
            ));
        }
    }
    let shim_path = c_dir.join("shims.c");
    write(&shim_path, &shims);
    sources.push(shim_path);
    compile(&sources, &c_dir);
    write(&out.join("filters.rs"), &index(&modules));
}

/// The rank-one style of every filter: feature `size-first` (the `generated` crate's
/// feature of the same name) prints the looped correction.
fn rank_one() -> RankOneStyle {
    if env::var_os("CARGO_FEATURE_SIZE_FIRST").is_some() {
        RankOneStyle::Looped
    } else {
        RankOneStyle::DEFAULT
    }
}

/// `-O2` at most: the profile's level below it (tests: opt-level 1), and `-O2` rather than
/// the release profile's 3, the level the README and the C example recommend (the
/// benchmarks time the C at `-O2` against the Rust at opt-level 3).
fn opt_level() -> u32 {
    match env::var("OPT_LEVEL").as_deref() {
        Ok("0") => 0,
        Ok("1") => 1,
        _ => 2,
    }
}

/// Compiles the files into static libraries, on two threads (the two halves of the list).
fn compile(sources: &[PathBuf], include: &Path) {
    let half = sources.len().div_ceil(2);
    std::thread::scope(|s| {
        for (k, part) in sources.chunks(half.max(1)).enumerate() {
            s.spawn(move || {
                let mut build = cc::Build::new();
                build
                    .files(part)
                    .include(include)
                    .std("c99")
                    .opt_level(opt_level())
                    .warnings(true)
                    .extra_warnings(true)
                    .flag("-Wpedantic")
                    .warnings_into_errors(true);
                for flag in FLAGS {
                    build.flag(flag);
                }
                build.compile(&format!("generated_c_{k}"));
            });
        }
    });
}

/// Test glue for one filter: what the Rust side needs that the C API gives as a type
/// (its size, the arrays inside it, the inputs struct).
fn shim(p: &str, precision: Precision) -> String {
    let s = match precision {
        Precision::F64 => "double",
        Precision::F32 => "float",
    };
    format!(
        "#include \"{p}.h\"\n\
         uint32_t {p}_shim_size(void) {{ return (uint32_t)sizeof({p}_filter); }}\n\
         {s} *{p}_shim_x({p}_filter *f) {{ return f->x; }}\n\
         {s} *{p}_shim_p({p}_filter *f) {{ return f->p; }}\n\
         {p}_params *{p}_shim_params({p}_filter *f) {{ return &f->params; }}\n\
         void {p}_shim_predict({p}_filter *f, {s} dt, const {s} *u) {{\n    \
         {p}_inputs inputs;\n    {p}_inputs_from_flat(&inputs, u);\n    {p}_predict(f, dt, &inputs);\n}}\n\
         int32_t {p}_shim_update_row({p}_filter *f, uint32_t row, {s} y, const {s} *u, {p}_innovation *innovation) {{\n    \
         {p}_inputs inputs;\n    {p}_inputs_from_flat(&inputs, u);\n    \
         return {p}_update_row(f, ({p}_row)row, y, &inputs, innovation);\n}}\n\
         bool {p}_shim_update_measurement({p}_filter *f, uint32_t m, const {s} *y, uint32_t n, const {s} *u, int32_t *result, {p}_innovation *innovation) {{\n    \
         {p}_inputs inputs;\n    {p}_inputs_from_flat(&inputs, u);\n    \
         return {p}_update_measurement(f, m, y, n, &inputs, result, innovation);\n}}\n\
         void {p}_shim_set_row_enabled({p}_filter *f, uint32_t row, bool on) {{ {p}_set_row_enabled(f, ({p}_row)row, on); }}\n\n"
    )
}

/// The Rust declarations of one filter's functions and its `Api` table.
fn rust_module(p: &str, precision: Precision) -> String {
    let s = precision.as_str();
    let f = "*mut c_void";
    let mut m = String::new();
    let _ = writeln!(m, "use core::ffi::{{c_char, c_void}};");
    let _ = writeln!(m, "use crate::{{Api, CInnovation, CSpan}};");
    let _ = writeln!(m, "extern \"C\" {{");
    let decls = [
        ("shim_size", "() -> u32".to_owned()),
        ("init", format!("(f: {f})")),
        ("shim_x", format!("(f: {f}) -> *mut {s}")),
        ("shim_p", format!("(f: {f}) -> *mut {s}")),
        ("shim_params", format!("(f: {f}) -> *mut c_void")),
        ("shim_predict", format!("(f: {f}, dt: {s}, u: *const {s})")),
        (
            "shim_update_row",
            format!("(f: {f}, row: u32, y: {s}, u: *const {s}, innovation: *mut CInnovation<{s}>) -> i32"),
        ),
        (
            "shim_update_measurement",
            format!("(f: {f}, m: u32, y: *const {s}, n: u32, u: *const {s}, result: *mut i32, innovation: *mut CInnovation<{s}>) -> bool"),
        ),
        ("shim_set_row_enabled", format!("(f: {f}, row: u32, on: bool)")),
        ("set_inhibited", format!("(f: {f}, i: u32, on: bool)")),
        ("state_name", "(i: u32) -> *const c_char".to_owned()),
        ("row_name", "(r: u32) -> *const c_char".to_owned()),
        ("block", "(k: u32) -> *const CSpan".to_owned()),
        ("measurement", "(m: u32) -> *const CSpan".to_owned()),
        ("input", "(k: u32) -> *const CSpan".to_owned()),
        ("quaternion", "(k: u32) -> *const CSpan".to_owned()),
        ("cov_slot", "(i: u32, j: u32) -> i32".to_owned()),
        ("param_name", "(k: u32) -> *const c_char".to_owned()),
        (
            "param",
            format!("(params: *mut c_void, name: *const c_char, len: *mut u32) -> *mut {s}"),
        ),
    ];
    for (name, sig) in &decls {
        let _ = writeln!(m, "    #[link_name = \"{p}_{name}\"]\n    fn {name}{sig};");
    }
    let _ = writeln!(m, "}}");
    let _ = writeln!(m, "/// The functions of the C filter `{p}_*`.");
    let _ = writeln!(m, "pub static API: Api<{s}> = Api {{");
    let _ = writeln!(m, "    prefix: \"{p}\",");
    for (name, _) in &decls {
        let _ = writeln!(m, "    {name},");
    }
    let _ = writeln!(m, "    meta: std::sync::OnceLock::new(),\n}};");
    let _ = writeln!(
        m,
        "/// A new C filter `{p}` (`{p}_init`: the spec's defaults).\n\
         pub fn filter() -> crate::CFilter<{s}> {{\n    crate::CFilter::new(&API)\n}}"
    );
    m
}

/// `filters.rs`: the modules `f64::<name>`, `f32::<name>` and `for_each_filter!`.
fn index(modules: &[(Precision, String, String)]) -> String {
    let mut out = format!(
        "/// Whether every row's covariance correction is the shared loop (feature `size-first`).\n\
         pub const RANK_ONE_LOOPED: bool = {};\n",
        rank_one() == RankOneStyle::Looped
    );
    for precision in [Precision::F64, Precision::F32] {
        let p = precision.as_str();
        let _ = writeln!(out, "/// Every C filter in `{p}`.\npub mod {p} {{");
        for (_, name, module) in modules.iter().filter(|(q, _, _)| *q == precision) {
            let _ = writeln!(
                out,
                "    /// `{name}` in `{p}` (prefix `{name}_{p}`).\n    pub mod {name} {{"
            );
            for line in module.lines() {
                let _ = writeln!(out, "        {line}");
            }
            let _ = writeln!(out, "    }}");
        }
        let _ = writeln!(out, "}}");
    }
    let mut names: Vec<&str> = modules.iter().map(|(_, n, _)| n.as_str()).collect();
    names.dedup();
    let _ = writeln!(
        out,
        "/// Invokes `$m!(name)` for every C filter (the `generated` crate's names).\n\
         #[macro_export]\nmacro_rules! for_each_filter {{\n    ($m:ident) => {{"
    );
    for n in names {
        let _ = writeln!(out, "        $m!({n});");
    }
    let _ = writeln!(out, "    }};\n}}");
    out
}

/// Writes `text` unless the file already holds it (keeps cc's and rustc's inputs' times).
fn write(path: &Path, text: &str) {
    if fs::read_to_string(path).is_ok_and(|old| old == text) {
        return;
    }
    fs::write(path, text).unwrap_or_else(|e| fail(&format!("{}: {e}", path.display())));
}

fn fail(msg: &str) -> ! {
    eprintln!("{msg}");
    std::process::exit(1);
}
