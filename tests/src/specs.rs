//! Loading the example specs of `estimator-spec/specs/` for tests.

use std::path::PathBuf;

use estimator_spec::model::Estimator;

/// Path of `estimator-spec/specs/<name>.est`.
pub fn spec_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../estimator-spec/specs")
        .join(format!("{name}.est"))
}

/// Parses and checks `estimator-spec/specs/<name>.est`; the error is the rendered diagnostics.
pub fn load_spec(name: &str) -> Result<Estimator, String> {
    let path = spec_path(name);
    let source = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    estimator_spec::parse_str(&format!("{name}.est"), &source).map_err(|d| d.to_string())
}

/// The tracking observer (Table 3 of the report).
pub fn tracking() -> Result<Estimator, String> {
    load_spec("tracking")
}
