//! The estimator spec language: a small declarative description of a Kalman filter
//! (states, process model, sensor models, noises), its parser, its validation with
//! precise diagnostics, and the checked [`model::Estimator`] every later stage consumes.
//!
//! This crate does not depend on the code generator.

pub mod ast;
pub mod diag;
pub mod eval;
pub mod model;
pub mod parse;

pub use diag::{Diagnostic, Diagnostics};
mod check;

use std::path::Path;

/// Parses and checks the spec `source` (named `file_name` in diagnostics).
pub fn parse_str(file_name: &str, source: &str) -> Result<model::Estimator, Diagnostics> {
    let mut diags = Vec::new();
    let file = parse::parse_file(source, &mut diags);
    let checked = check::check(&file, &mut diags);
    match checked {
        Some(estimator) if diags.is_empty() => Ok(estimator),
        _ => Err(Diagnostics::new(file_name, source, diags)),
    }
}

/// Reads, parses and checks the spec at `path`; a read error is a diagnostic too.
pub fn load_file(path: &Path) -> Result<model::Estimator, Diagnostics> {
    let name = path.display().to_string();
    match std::fs::read_to_string(path) {
        Ok(source) => parse_str(&name, &source),
        Err(e) => Err(Diagnostics::new(
            &name,
            "",
            vec![Diagnostic {
                message: format!("cannot read `{name}`: {e}"),
                span: None,
                label: String::new(),
                secondary: Vec::new(),
                notes: Vec::new(),
            }],
        )),
    }
}
