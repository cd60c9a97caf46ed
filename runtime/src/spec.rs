//! From a spec file to the built-in filter generated from it: `estc run SPEC` runs the
//! filter that `generated` compiled, so the file's checked model must be the built-in
//! one (spans and doc comments aside), or the run would silently use another model.

use std::path::Path;

use crate::filter::{by_name, names, DynFilter};

/// Why a spec file does not give a built-in filter.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SpecError {
    /// The file's diagnostics as `estc check` renders them (each already headed `error`,
    /// with file, line and column): print as they are.
    Invalid(String),
    /// The file is valid but is not (or differs from) a built-in filter.
    NotBuiltin(String),
}

impl std::fmt::Display for SpecError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SpecError::Invalid(d) | SpecError::NotBuiltin(d) => f.write_str(d.trim_end()),
        }
    }
}

impl std::error::Error for SpecError {}

/// The checked model's `Debug` text without spans and doc comments (the parts that do
/// not change what the filter computes).
fn normalized(spec: &estimator_spec::model::Estimator) -> String {
    let text = format!("{spec:?}");
    let mut out = String::with_capacity(text.len());
    let mut rest = text.as_str();
    loop {
        let span = rest.find("span: Span {");
        let doc = rest.find("doc: \"");
        let (at, is_span) = match (span, doc) {
            (Some(s), Some(d)) if s < d => (s, true),
            (Some(s), None) => (s, true),
            (_, Some(d)) => (d, false),
            (None, None) => break,
        };
        out.push_str(&rest[..at]);
        let tail = &rest[at..];
        let end = if is_span {
            tail.find('}').map(|e| e + 1)
        } else {
            // The end of a Debug-escaped string: the first unescaped quote after `doc: "`.
            let body = &tail[6..];
            let mut escaped = false;
            body.char_indices()
                .find(|&(_, c)| {
                    let close = c == '"' && !escaped;
                    escaped = c == '\\' && !escaped;
                    close
                })
                .map(|(i, _)| 6 + i + 1)
        };
        let Some(end) = end else { break };
        rest = &tail[end..];
    }
    out.push_str(rest);
    out
}

/// Loads `file`, checks it, and returns the built-in filter of the same estimator name,
/// provided the two checked models agree.
pub fn builtin_for_file(file: &Path) -> Result<Box<dyn DynFilter + Send>, SpecError> {
    let spec = estimator_spec::load_file(file).map_err(|d| SpecError::Invalid(d.render(false)))?;
    let filter = by_name(&spec.name).ok_or_else(|| {
        SpecError::NotBuiltin(format!(
            "{}: estimator `{}` is not one of the built-in filters ({}); add the spec to \
             estimator-spec/specs/ and rebuild",
            file.display(),
            spec.name,
            names().join(", ")
        ))
    })?;
    let builtin = estimator_spec::parse_str(&format!("{}.est", spec.name), filter.source())
        .map_err(|d| SpecError::Invalid(d.render(false)))?;
    if normalized(&spec) != normalized(&builtin) {
        return Err(SpecError::NotBuiltin(format!(
            "{}: estimator `{}` differs from the built-in `{}` (compiled from \
             estimator-spec/specs/); rebuild with this spec in estimator-spec/specs/ to run it",
            file.display(),
            spec.name,
            spec.name
        )));
    }
    Ok(filter)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn specs() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../estimator-spec/specs")
    }

    #[test]
    fn the_shipped_specs_are_their_builtins_and_edits_are_refused() {
        for n in names() {
            let f = builtin_for_file(&specs().join(format!("{n}.est"))).expect(n);
            assert_eq!(f.name(), n);
        }
        let dir = std::env::temp_dir().join(format!("runtime_spec_{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let src = std::fs::read_to_string(specs().join("tracking.est")).expect("read");
        // Comments and layout do not matter; a changed number does.
        let cosmetic = dir.join("cosmetic.est");
        std::fs::write(
            &cosmetic,
            format!(
                "// a comment\n\n{}",
                src.replace("/// Gyro bias", "/// The gyro bias")
            ),
        )
        .expect("w");
        assert!(builtin_for_file(&cosmetic).is_ok());
        let changed = dir.join("changed.est");
        std::fs::write(
            &changed,
            src.replace("variance = 1e-3;", "variance = 2e-3;"),
        )
        .expect("w");
        let e = builtin_for_file(&changed)
            .map(|_| ())
            .expect_err("differs")
            .to_string();
        assert!(e.contains("differs from the built-in"), "{e}");
        let other = dir.join("other.est");
        std::fs::write(
            &other,
            src.replace("estimator tracking;", "estimator mine;"),
        )
        .expect("w");
        let e = builtin_for_file(&other)
            .map(|_| ())
            .expect_err("unknown")
            .to_string();
        assert!(e.contains("not one of the built-in"), "{e}");
    }
}
