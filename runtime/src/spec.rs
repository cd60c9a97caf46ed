//! From a spec file to a filter: `estc run SPEC` runs the compiled code when the file's
//! checked model is a built-in one (spans and doc comments aside), and any other valid
//! spec through the IR interpreter — the same operations either way.

use std::path::Path;

pub use estimator_spec::model::Compass;
use estimator_spec::model::Estimator;

use crate::filter::{builtin_source, compiled, interpreted, DynFilter};

/// What the run loop reads of a spec besides its filter: the nominal `period` (the IMU
/// is averaged to it, [`crate::average`]) and per measurement its `delay` and `compass`
/// reference.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SpecInfo {
    /// The spec's period [s]; `None` when unknown (no averaging unless the run config
    /// gives `average_period`).
    pub period: Option<f64>,
    pub measurements: Vec<MeasurementInfo>,
}

/// A measurement's `delay = …;` (0 when not given) and `compass = p;` (the reference
/// parameter and the attitude input).
#[derive(Clone, Debug, PartialEq)]
pub struct MeasurementInfo {
    pub name: String,
    pub delay: f64,
    pub compass: Option<Compass>,
}

impl SpecInfo {
    /// The info of a checked spec.
    pub fn of(spec: &Estimator) -> Self {
        SpecInfo {
            period: Some(spec.period.default),
            measurements: spec
                .measurements
                .iter()
                .map(|m| MeasurementInfo {
                    name: m.name.clone(),
                    delay: m.delay,
                    compass: m.compass.clone(),
                })
                .collect(),
        }
    }

    /// The info of the shipped spec `name`, if there is one.
    pub fn builtin(name: &str) -> Option<Self> {
        let source = builtin_source(name)?;
        let spec = estimator_spec::parse_str(&format!("{name}.est"), source).ok()?;
        Some(Self::of(&spec))
    }

    /// The info of `f`'s shipped spec (a filter of `crate::filter::by_name`), or none
    /// (no period, no delay, no compass) for a filter of another name.
    pub fn for_filter(f: &dyn DynFilter) -> Self {
        Self::builtin(f.name()).unwrap_or_default()
    }

    /// Measurement `name`'s info.
    pub fn measurement(&self, name: &str) -> Option<&MeasurementInfo> {
        self.measurements.iter().find(|m| m.name == name)
    }
}

/// A spec file loaded: its filter, how it runs, and its [`SpecInfo`].
pub struct Loaded {
    pub filter: Box<dyn DynFilter + Send>,
    pub engine: Engine,
    pub info: SpecInfo,
}

/// Why a spec file gives no filter: its diagnostics as `estc check` renders them (each
/// already headed `error`, with file, line and column), to print as they are.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SpecError(pub String);

impl std::fmt::Display for SpecError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.0.trim_end())
    }
}

impl std::error::Error for SpecError {}

/// How a spec file is run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Engine {
    /// The module `generated` compiled from the same spec.
    Compiled,
    /// The IR interpreter.
    Interpreted,
}

/// The checked model's `Debug` text without spans, doc comments and the source's hash (the
/// parts that do not change what the filter computes).
fn normalized(spec: &Estimator) -> String {
    let spec = Estimator {
        source_hash: Default::default(),
        ..spec.clone()
    };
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

/// Loads and checks `file`; its filter — compiled when it is a built-in spec, else
/// interpreted (`prefer` = [`Engine::Interpreted`] forces the interpreter).
pub fn filter_for_file(
    file: &Path,
    prefer: Engine,
) -> Result<(Box<dyn DynFilter + Send>, Engine), SpecError> {
    load(file, prefer).map(|l| (l.filter, l.engine))
}

/// [`filter_for_file`] with the spec's [`SpecInfo`].
pub fn load(file: &Path, prefer: Engine) -> Result<Loaded, SpecError> {
    let spec = estimator_spec::load_file(file).map_err(|d| SpecError(d.render(false)))?;
    let info = SpecInfo::of(&spec);
    if prefer == Engine::Compiled && is_builtin(&spec) {
        if let Some(filter) = compiled(&spec.name) {
            return Ok(Loaded {
                filter,
                engine: Engine::Compiled,
                info,
            });
        }
    }
    Ok(Loaded {
        filter: interpreted(&spec),
        engine: Engine::Interpreted,
        info,
    })
}

/// Whether `spec` is the built-in spec of its name (comments and layout aside).
pub fn is_builtin(spec: &Estimator) -> bool {
    let Some(source) = builtin_source(&spec.name) else {
        return false;
    };
    estimator_spec::parse_str(&format!("{}.est", spec.name), source)
        .is_ok_and(|builtin| normalized(spec) == normalized(&builtin))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::names;

    fn specs() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../estimator-spec/specs")
    }

    #[test]
    fn shipped_specs_run_compiled_and_edited_ones_interpreted() {
        // Without the compiled modules, every spec runs interpreted.
        let builtin = if cfg!(feature = "compiled") {
            Engine::Compiled
        } else {
            Engine::Interpreted
        };
        for n in names() {
            let (f, engine) =
                filter_for_file(&specs().join(format!("{n}.est")), Engine::Compiled).expect(n);
            assert_eq!((f.name(), engine), (n, builtin));
        }
        let dir = std::env::temp_dir().join(format!("runtime_spec_{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let src = std::fs::read_to_string(specs().join("tracking.est")).expect("read");
        let cases = [
            // Comments and layout do not matter; a changed number or name does.
            (
                "cosmetic",
                format!(
                    "// a comment\n\n{}",
                    src.replace("/// Gyro bias", "/// The gyro bias")
                ),
                builtin,
            ),
            (
                "changed",
                src.replace("variance = 1e-3;", "variance = 2e-3;"),
                Engine::Interpreted,
            ),
            (
                "other",
                src.replace("estimator tracking;", "estimator mine;"),
                Engine::Interpreted,
            ),
        ];
        for (name, text, want) in cases {
            let path = dir.join(format!("{name}.est"));
            std::fs::write(&path, text).expect("write");
            let (_, engine) = filter_for_file(&path, Engine::Compiled).expect(name);
            assert_eq!(engine, want, "{name}");
        }
        let (_, engine) =
            filter_for_file(&specs().join("tracking.est"), Engine::Interpreted).expect("forced");
        assert_eq!(engine, Engine::Interpreted);
    }
}
