//! Compiles every shipped spec (`estimator_spec::shipped`) into `OUT_DIR`: one Rust module per spec
//! and precision (`<name>_f64.rs`, `<name>_f32.rs`), plus `filters.rs` declaring them.
//! A spec error fails the build with the same diagnostics `estc check` prints.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::{env, fs};

use codegen::emit::{emit_rust, RustOptions};
use codegen::lower::program::{self, RankOneStyle};
use codegen::lower::LoweredFilter;
use estimator_spec::model::Precision;
use estimator_spec::shipped::SHIPPED;

fn main() {
    let out_dir = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    // The specs are compiled into `estimator-spec` (`shipped`): when one changes, that
    // build-dependency is rebuilt and cargo reruns this script.
    println!("cargo:rerun-if-changed=build.rs");

    let rank_one = if env::var_os("CARGO_FEATURE_SIZE_FIRST").is_some() {
        RankOneStyle::Looped
    } else {
        RankOneStyle::DEFAULT
    };
    // Features `f64` and `f32` (both by default) choose the precisions compiled: the
    // runtime needs only f64, the firmware only f32.
    let precisions: Vec<Precision> = [
        ("CARGO_FEATURE_F64", Precision::F64),
        ("CARGO_FEATURE_F32", Precision::F32),
    ]
    .into_iter()
    .filter(|(feature, _)| env::var_os(feature).is_some())
    .map(|(_, p)| p)
    .collect();
    let mut modules: Vec<(String, String, Precision)> = Vec::new();
    for shipped in SHIPPED {
        let spec = match shipped.load() {
            Ok(s) => s,
            Err(diags) => fail(&diags.render(false)),
        };
        let lowered = LoweredFilter::new(&spec);
        let ir = program::build(&lowered, rank_one);
        let source_name = shipped.source_name();
        for &precision in &precisions {
            let options = RustOptions {
                precision,
                source_name: source_name.clone(),
            };
            let text = match emit_rust(&lowered, &ir, &options) {
                Ok(text) => text,
                Err(e) => fail(&format!("{}: {e}", shipped.file)),
            };
            let file = format!("{}_{}.rs", spec.name, precision.as_str());
            write(&out_dir.join(&file), &text);
        }
        let doc = spec.doc.lines().next().unwrap_or("").trim().to_owned();
        modules.push((spec.name.clone(), doc, spec.precision));
    }
    let mut index = format!(
        "/// Whether every row's covariance correction is the shared loop (feature `size-first`).\n\
         pub const RANK_ONE_LOOPED: bool = {};\n",
        rank_one == RankOneStyle::Looped
    );
    for &precision in &precisions {
        let p = precision.as_str();
        let _ = writeln!(index, "/// Every filter in `{p}`.\npub mod {p} {{");
        for (name, doc, _) in &modules {
            let _ = writeln!(
                index,
                "    #[doc = {doc:?}]\n    #[allow(non_snake_case, clippy::all, clippy::pedantic)]\n    \
                 pub mod {name} {{ include!(concat!(env!(\"OUT_DIR\"), \"/{name}_{p}.rs\")); }}"
            );
        }
        let _ = writeln!(index, "}}");
    }
    for (name, _, precision) in modules.iter().filter(|m| precisions.contains(&m.2)) {
        let _ = writeln!(index, "pub use {}::{name};", precision.as_str());
    }
    // `for_each_filter!(m)` expands `m!(name);` for every spec, for tests and benches.
    let calls: String = modules
        .iter()
        .map(|(name, _, _)| format!(" $m!({name});"))
        .collect();
    let _ = writeln!(
        index,
        "/// Expands `$m!(name);` once per generated filter (tests and benches iterate with it).\n\
         #[macro_export]\nmacro_rules! for_each_filter {{ ($m:ident) => {{{calls} }}; }}"
    );
    write(&out_dir.join("filters.rs"), &index);
}

fn write(path: &Path, text: &str) {
    // Only touch the file when it changes, so unchanged specs do not recompile.
    if fs::read_to_string(path).is_ok_and(|old| old == text) {
        return;
    }
    if let Err(e) = fs::write(path, text) {
        fail(&format!("cannot write {}: {e}", path.display()));
    }
}

fn fail(message: &str) -> ! {
    eprintln!("{message}");
    std::process::exit(1);
}
