//! Your filter in your own crate: a Kalman filter spec (the language of
//! `docs/spec-language.md`) compiled into a Rust module while your crate compiles.
//!
//! - [`estimator!`]`{ … }` takes the spec inline;
//! - [`include_estimator!`]`("filters/my.est")` reads it from a file, relative to your
//!   crate's root (`CARGO_MANIFEST_DIR`), and rebuilds your crate when the file changes.
//!
//! Both expand to `pub mod <estimator name> { … }`: the module `estc gen` prints for the
//! spec (in the spec's precision, with the default options), documented with the spec's
//! `//!` doc. Put the macro where a `mod` item may go; to choose the module's visibility
//! or path, wrap it (`mod filters { estimator_macros::estimator! { … } }`).
//!
//! The generated code refers to `estimator_core::…` (reject reasons, masks, the
//! `estimator_core::Filter` trait), so a crate that uses the macros depends on
//! `estimator-core` too:
//!
//! ```toml
//! [dependencies]
//! estimator-core = "0.1"
//! estimator-macros = "0.1"
//! ```
//!
//! ```
//! estimator_macros::estimator! {
//!     //! A cart on a rail: position and velocity, the position measured.
//!     estimator cart;
//!     period dt = 0.01;
//!     state p: scalar { init_var = 1.0; }
//!     state v: scalar { noise density = 0.1; }
//!     process { p = p + dt * v; }
//!     measurement pos: scalar { model = p; variance = 0.01; }
//! }
//!
//! let mut filter = cart::Filter::new();
//! filter.predict(0.01, &cart::Inputs::default());
//! match filter.update_pos(0.02) {
//!     Ok(innovation) => assert!(innovation.s > 0.0),
//!     Err(reason) => panic!("rejected: {reason:?}"),
//! }
//! assert!(filter.state.p() > 0.0);
//! ```
//!
//! # Errors
//!
//! A spec with errors does not compile: every diagnostic `estc check` would print
//! becomes a `compile_error!` in the same words. For an inline spec each is reported at
//! the offending tokens of the macro's input (secondary places, such as where a
//! duplicated name was first defined, are named by file, line and column in the
//! message); for a file, at the path literal, with `path:line:column` and the
//! diagnostic as `estc check` renders it (source line, marker, notes).
//!
//! An inline spec is read as written, comments included, from the macro call's source
//! text. When the compiler has no such text (the macro called by another macro with
//! tokens from elsewhere), the tokens themselves are the spec; errors are still reported
//! at the right tokens, or at the whole macro call if they cannot be matched.
//!
//! Inline, the spec's tokens must also be Rust tokens: unbalanced brackets, characters
//! Rust does not lex (`'`, `` ` ``, …) or malformed numbers are rejected by the compiler
//! before the macro runs, in its own words. `include_estimator!` has no such limits.
//!
//! # Paths
//!
//! `include_estimator!`'s path is relative to the directory of your `Cargo.toml`
//! (absolute paths are kept). When the environment variable
//! `ESTIMATOR_MACROS_BASE_DIR` is set, it takes the place of `CARGO_MANIFEST_DIR`: test
//! harnesses such as trybuild build your test files as a crate of their own elsewhere,
//! and set it to your crate's root.

mod file;
mod inline;
mod pipeline;
mod report;
mod tokens;

use proc_macro::TokenStream;

/// A Kalman filter spec, inline, compiled into `pub mod <estimator name> { … }`.
///
/// ```
/// estimator_macros::estimator! {
///     estimator level;
///     period dt = 1.0;
///     state h: scalar { noise variance = 1e-4; }
///     measurement gauge: scalar { model = h; variance = 0.04; }
/// }
/// let mut filter = level::Filter::new();
/// filter.predict(1.0, &level::Inputs::default());
/// assert!(filter.update_gauge(0.5).is_ok());
/// ```
///
/// See the [crate documentation](crate) for errors and the module's shape.
#[proc_macro]
pub fn estimator(input: TokenStream) -> TokenStream {
    inline::expand(input.into()).into()
}

/// The Kalman filter spec in a file, relative to the crate root, compiled into
/// `pub mod <estimator name> { … }`; the crate is rebuilt when the file changes.
///
/// ```
/// // A spec file of this crate (in yours: "filters/my.est", beside Cargo.toml).
/// estimator_macros::include_estimator!("tests/ui/specs/cart.est");
///
/// let mut filter = cart::Filter::new();
/// filter.predict(0.1, &cart::Inputs::default());
/// assert!(filter.update_pos(0.2).is_ok());
/// assert!(filter.state.p() > 0.0);
/// ```
///
/// See the [crate documentation](crate) for errors and paths.
#[proc_macro]
pub fn include_estimator(input: TokenStream) -> TokenStream {
    file::expand(input.into()).into()
}

/// The expansions on any input, outside a macro (proc-macro2 is then in fallback mode
/// throughout, spans are its own): an error or a module, never a panic.
#[cfg(test)]
mod tests {
    use std::path::{Path, PathBuf};

    use proc_macro2::TokenStream;

    fn workspace(path: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
    }

    fn errors(out: &TokenStream) -> usize {
        out.to_string().matches("compile_error").count()
    }

    fn path_literal(path: &Path) -> TokenStream {
        let path = path.to_str().expect("a UTF-8 path");
        quote::quote!(#path)
    }

    /// Every bad spec of `estimator-spec`'s fixtures that lexes as Rust tokens, inline
    /// and from its file: errors, as many as `estc check` reports.
    #[test]
    fn every_bad_fixture_is_errors() {
        let dir = workspace("estimator-spec/tests/fixtures/bad");
        let mut inline = 0;
        for entry in std::fs::read_dir(&dir).expect("the fixtures") {
            let path = entry.expect("a fixture").path();
            let expected = estimator_spec::load_file(&path)
                .expect_err("a bad spec")
                .len();
            let from_file = crate::file::expand(path_literal(&path));
            assert_eq!(errors(&from_file), expected, "{}", path.display());
            let text = std::fs::read_to_string(&path).unwrap_or_default();
            if let Ok(tokens) = text.parse::<TokenStream>() {
                let out = crate::inline::expand(tokens);
                assert!(errors(&out) >= 1, "{}: {out}", path.display());
                inline += 1;
            }
        }
        assert!(inline >= 25, "only {inline} fixtures lexed");
    }

    #[test]
    fn a_shipped_spec_is_its_module_and_tracked() {
        let path = workspace("estimator-spec/specs/orientation.est");
        let out = crate::file::expand(path_literal(&path)).to_string();
        assert_eq!(errors(&out.parse().unwrap()), 0, "{out}");
        assert!(out.contains("pub mod orientation"));
        assert!(out.contains("include_bytes"));
        let inline =
            crate::inline::expand(std::fs::read_to_string(&path).unwrap().parse().unwrap());
        assert!(inline.to_string().contains("pub mod orientation"));
    }

    /// Token soups: every one an error, none a panic.
    #[test]
    fn malformed_input_is_an_error() {
        let deep = format!(
            "estimator e; period dt = {}1{};",
            "(".repeat(5000),
            ")".repeat(5000)
        );
        let long = format!("estimator e; period dt = 1{};", "0".repeat(10_000));
        let inputs = [
            "",
            ";",
            "estimator",
            "estimator e; period",
            "{ } [ ] ( )",
            "fn main() { println!(\"hi\"); }",
            "'a 'b \"string\" b'x' 1u8 2.5f32 r#type",
            "estimator r#fn; period dt = 0.1; state x: scalar; measurement m: scalar { model = x; variance = 1; }",
            "#![doc = 1] #[cfg(x)] estimator e;",
            deep.as_str(),
            long.as_str(),
        ];
        for input in inputs {
            let tokens: TokenStream = input.parse().expect("lexes");
            let out = crate::inline::expand(tokens);
            assert!(errors(&out) >= 1, "{input:?}: {out}");
        }
        for args in [
            "",
            "x",
            "1",
            "\"a\" \"b\"",
            "b\"x.est\"",
            "\"\"",
            "\"/nonexistent/x.est\"",
        ] {
            let out = crate::file::expand(args.parse().expect("lexes"));
            assert_eq!(errors(&out), 1, "{args:?}: {out}");
        }
    }
}
