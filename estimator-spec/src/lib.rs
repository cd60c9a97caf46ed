//! The estimator spec language: a small declarative description of a Kalman filter
//! (states, process model, sensor models, noises), its parser, its validation with
//! precise diagnostics, and the checked [`model::Estimator`] every later stage consumes.
//!
//! This crate does not depend on the code generator.

pub mod ast;
pub mod diag;
pub mod eval;
pub mod limits;
pub mod model;
pub mod parse;
pub mod shipped;
mod source;

pub use check::generated_names::camel as row_variant_name;
pub use diag::{Diagnostic, Diagnostics};
mod check;

use std::path::Path;

/// Parses and checks the spec source `raw` (named `file_name` in diagnostics); the model's
/// [`model::SourceHash`] is the sha256 of `raw`'s bytes as given.
///
/// A leading byte-order mark is skipped and CR-only line ends count as line ends; a file larger than [`limits::MAX_SOURCE_LEN`] is refused unread.
pub fn parse_str(file_name: &str, raw: &str) -> Result<model::Estimator, Diagnostics> {
    let source = source::normalize(raw);
    if source.len() > limits::MAX_SOURCE_LEN {
        return Err(too_large(file_name, &source));
    }
    let mut diags = Vec::new();
    let file = parse::parse_file(&source, &mut diags);
    if parse::stopped_early(&diags) {
        return Err(Diagnostics::new(file_name, &source, diags));
    }
    let checked = check::check(&file, &mut diags);
    match checked {
        Some(estimator) if diags.is_empty() => Ok(model::Estimator {
            source_hash: model::SourceHash::of(raw.as_bytes()),
            ..estimator
        }),
        _ => Err(Diagnostics::new(file_name, &source, diags)),
    }
}

fn too_large(file_name: &str, source: &str) -> Diagnostics {
    let at = model::Span { start: 0, end: 0 };
    let d = Diagnostic::new(at, "spec file too large")
        .label(format!(
            "the file has {} bytes, expected at most {}",
            source.len(),
            limits::MAX_SOURCE_LEN
        ))
        .note("see the limits in docs/spec-language.md");
    // Only the start of the first line is kept for rendering: the rest is never read.
    let first_line: String = source
        .lines()
        .next()
        .unwrap_or("")
        .chars()
        .take(80)
        .collect();
    Diagnostics::new(file_name, &first_line, vec![d])
}

/// Reads, parses and checks the spec at `path`; a read error is a diagnostic too (a file
/// that is not UTF-8 is one at the first invalid byte; one larger than
/// [`limits::MAX_SOURCE_LEN`] is refused without reading it all).
pub fn load_file(path: &Path) -> Result<model::Estimator, Diagnostics> {
    load_file_as(path, &path.display().to_string())
}

/// [`load_file`] with the file called `name` in diagnostics: a build script reads a spec
/// at its absolute path but names it as its user wrote it, relative to the crate.
pub fn load_file_as(path: &Path, name: &str) -> Result<model::Estimator, Diagnostics> {
    let bytes = read_limited(path).map_err(|e| {
        let message = format!("cannot read `{name}`: {e}");
        Diagnostics::new(name, "", vec![unlocated(message)])
    })?;
    match String::from_utf8(bytes) {
        Ok(source) => parse_str(name, &source),
        Err(e) => Err(not_utf8(name, e)),
    }
}

/// The file's bytes, or at most one more than the size limit (enough to refuse it).
fn read_limited(path: &Path) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let mut bytes = Vec::new();
    let limit = limits::MAX_SOURCE_LEN as u64 + 1;
    std::fs::File::open(path)?
        .take(limit)
        .read_to_end(&mut bytes)?;
    Ok(bytes)
}

fn not_utf8(name: &str, e: std::string::FromUtf8Error) -> Diagnostics {
    let at = e.utf8_error().valid_up_to();
    let text = String::from_utf8_lossy(e.as_bytes()).into_owned();
    // Lossy decoding keeps the valid prefix byte for byte.
    let span = model::Span {
        start: at,
        end: at + '\u{fffd}'.len_utf8(),
    };
    let d = Diagnostic::new(span, "the file is not valid UTF-8")
        .label("invalid byte here")
        .note("expected a UTF-8 text file");
    Diagnostics::new(name, &text, vec![d])
}

fn unlocated(message: String) -> Diagnostic {
    Diagnostic {
        message,
        span: None,
        label: String::new(),
        secondary: Vec::new(),
        notes: Vec::new(),
    }
}
