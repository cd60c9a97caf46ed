//! `include_estimator!("path")`: the spec file at a path relative to the crate root,
//! its module, and the file included as bytes so that the crate rebuilds when it changes.

use std::path::{Path, PathBuf};

use proc_macro2::TokenStream;
use syn::parse::{ParseStream, Parser};
use syn::{LitStr, Token};

use crate::pipeline::{self, Compiled};
use crate::report;

/// When set, this environment variable replaces `CARGO_MANIFEST_DIR` as the directory
/// relative paths start from: for test harnesses, such as trybuild, that compile a
/// crate's test files as a crate of their own elsewhere.
pub const BASE_DIR_VAR: &str = "ESTIMATOR_MACROS_BASE_DIR";

const EXPECTED_PATH: &str = "expected the spec file's path as one string literal, relative \
                             to the crate root: `include_estimator!(\"filters/my.est\")`";

/// The expansion of `include_estimator!(input)`.
pub fn expand(input: TokenStream) -> TokenStream {
    let literal = match path_literal.parse2(input) {
        Ok(literal) => literal,
        Err(e) => return e.to_compile_error(),
    };
    let (written, at) = (literal.value(), literal.span());
    let error = |message: &str| report::error(at, at, message);
    let path = match resolve(&written) {
        Ok(path) => path,
        Err(message) => return error(&message),
    };
    if let Err(e) = std::fs::metadata(&path) {
        // `estimator_spec::load_file`'s wording, and where the path led.
        return error(&format!(
            "cannot read `{written}`: {e}\n= the path is relative to the crate root \
             (`CARGO_MANIFEST_DIR`): {}",
            path.display()
        ));
    }
    let Some(tracked) = path.to_str() else {
        return error(&format!(
            "the path {} is not UTF-8: the crate could not be rebuilt when it changes",
            path.display()
        ));
    };
    match pipeline::in_fallback(|| pipeline::compile_file(&path, &written)) {
        Ok(Compiled::Module(module)) => report::module(&module, Some(tracked)),
        Ok(Compiled::Invalid(diagnostics)) => report::file_errors(&diagnostics, at),
        Ok(Compiled::Refused(message)) => error(&format!("{written}: {message}")),
        Err(internal) => error(&internal),
    }
}

/// One string literal without a suffix, and an optional comma.
fn path_literal(input: ParseStream) -> syn::Result<LitStr> {
    let literal: LitStr = input
        .parse()
        .map_err(|e| syn::Error::new(e.span(), EXPECTED_PATH))?;
    if !literal.suffix().is_empty() {
        return Err(syn::Error::new(literal.span(), EXPECTED_PATH));
    }
    if input.peek(Token![,]) {
        input.parse::<Token![,]>()?;
    }
    if !input.is_empty() {
        return Err(input.error(EXPECTED_PATH));
    }
    Ok(literal)
}

/// `written` against the crate root (absolute paths as they are).
fn resolve(written: &str) -> Result<PathBuf, String> {
    let path = Path::new(written);
    if path.is_absolute() {
        return Ok(path.to_owned());
    }
    let base = std::env::var_os(BASE_DIR_VAR)
        .or_else(|| std::env::var_os("CARGO_MANIFEST_DIR"))
        .ok_or_else(|| {
            format!(
                "cannot resolve `{written}`: `CARGO_MANIFEST_DIR` is not set (the path is \
                 relative to the crate root, which cargo names); build with cargo or give an \
                 absolute path"
            )
        })?;
    Ok(PathBuf::from(base).join(path))
}

#[cfg(test)]
mod tests {
    use super::*;
    use quote::quote;

    fn parse(tokens: TokenStream) -> Result<String, String> {
        path_literal
            .parse2(tokens)
            .map(|l| l.value())
            .map_err(|e| e.to_string())
    }

    #[test]
    fn one_string_literal_and_an_optional_comma() {
        assert_eq!(parse(quote!("a.est")), Ok("a.est".to_owned()));
        assert_eq!(parse(quote!(r"a.est",)), Ok("a.est".to_owned()));
        for bad in [
            quote!(),
            quote!(a),
            quote!(1),
            quote!(b"a.est"),
            quote!("a" "b"),
            quote!("a", "b"),
        ] {
            assert_eq!(parse(bad), Err(EXPECTED_PATH.to_owned()));
        }
        let suffixed: TokenStream = "\"a.est\"x".parse().unwrap();
        assert_eq!(parse(suffixed), Err(EXPECTED_PATH.to_owned()));
    }

    #[test]
    fn absolute_paths_are_kept() {
        assert_eq!(resolve("/x/y.est"), Ok(PathBuf::from("/x/y.est")));
    }
}
