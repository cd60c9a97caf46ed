//! The compiler, run inside the macro: a spec checked by `estimator-spec` and printed by
//! `codegen` exactly as `estc gen` prints it (the spec's precision, default options).
//!
//! Both read text through proc-macro2, and the spec parser takes byte offsets from its
//! spans. Inside a procedural macro proc-macro2 would hand text to the compiler, whose
//! tokens all carry the macro's call-site span and no offsets, so everything here runs
//! with proc-macro2 forced into its own lexer ([`in_fallback`]), as it runs in `estc`.

use std::any::Any;
use std::panic::{self, AssertUnwindSafe};
use std::path::Path;

use codegen::lower::program::RankOneStyle;
use estimator_spec::model::Estimator;
use estimator_spec::Diagnostics;

/// What a spec turned into.
pub enum Compiled {
    /// The printed module.
    Module(Module),
    /// The spec is not valid: every diagnostic `estc check` reports for it.
    Invalid(Diagnostics),
    /// A valid spec the printer refused (a constant that does not fit the precision).
    Refused(String),
}

/// A spec's generated module.
pub struct Module {
    /// The estimator's name: the module's name.
    pub name: String,
    /// The spec's `//!` documentation.
    pub doc: String,
    /// The module's items, as `estc gen` prints them.
    pub items: String,
}

/// Checks the spec `source` (called `file_name` in diagnostics) and prints its module;
/// `source_name` is the name in the module's header comment. Call it in [`in_fallback`].
pub fn compile_str(file_name: &str, source: &str, source_name: &str) -> Compiled {
    match estimator_spec::parse_str(file_name, source) {
        Ok(spec) => print(&spec, source_name),
        Err(diagnostics) => Compiled::Invalid(diagnostics),
    }
}

/// [`compile_str`] for the spec file at `path`, called `name` (as the user wrote it).
pub fn compile_file(path: &Path, name: &str) -> Compiled {
    match estimator_spec::load_file_as(path, name) {
        Ok(spec) => print(&spec, name),
        Err(diagnostics) => Compiled::Invalid(diagnostics),
    }
}

fn print(spec: &Estimator, source_name: &str) -> Compiled {
    let printed =
        codegen::emit::rust_module(spec, spec.precision, source_name, RankOneStyle::DEFAULT);
    match printed {
        Ok(items) => Compiled::Module(Module {
            name: spec.name.clone(),
            doc: spec.doc.clone(),
            items,
        }),
        Err(e) => Compiled::Refused(e.to_string()),
    }
}

/// Runs `f` with proc-macro2 in its fallback mode (restored afterwards, also when `f`
/// panics); a panic, a bug of the compiler, becomes an error message rather than
/// aborting the macro.
pub fn in_fallback<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    let _fallback = Fallback::force();
    panic::catch_unwind(AssertUnwindSafe(f)).map_err(|payload| internal_error(&*payload))
}

/// proc-macro2's own lexer while it lives. The mode is global to the macro crate; rustc
/// expands macros one at a time, so no other expansion sees it.
struct Fallback;

impl Fallback {
    fn force() -> Fallback {
        proc_macro2::fallback::force();
        Fallback
    }
}

impl Drop for Fallback {
    fn drop(&mut self) {
        proc_macro2::fallback::unforce();
    }
}

fn internal_error(payload: &(dyn Any + Send)) -> String {
    let what = payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".to_owned());
    format!("internal error of the estimator compiler: {what} (please report it with the spec)")
}
