//! Printers: a filter's IR written out as source code, one printer per language: Rust
//! ([`rust`]) and C99 ([`c`]), reading the same IR.
//!
//! [`generate`] (Rust) and [`generate_c`] (C) are the whole pipeline with every option a
//! user chooses (`estc gen`, `estc_build::Config`); [`check_file`] compares a file on disk
//! with what it would be now (`estc gen --check`, the build API's check mode).

pub mod c;
pub mod rust;
mod stale;

pub use c::{emit as emit_c, CFiles, COptions};
pub use rust::{emit as emit_rust, EmitError, RustOptions};
pub use stale::{check_file, diff_summary};

use std::fmt;
use std::path::Path;

use crate::ir::ParamRef;
use crate::lower::program::{self, RankOneStyle};
use crate::lower::{LowerOptions, LoweredFilter};
use estimator_spec::model::{Estimator, Precision, Type};

/// A runtime parameter's field in the generated `Params` struct, element included
/// (`S_g[3]`, `g0`, `q_w[1]`, `r_gyro[2]`, `gate_mag`, `floor_v[0]`, `prediction_limit`):
/// the names every printer gives the parameters, written once.
pub(crate) fn param_field(spec: &Estimator, p: ParamRef) -> String {
    let per_state = |prefix: &str, state: usize| {
        let (name, k) = spec
            .block_of(state)
            .map_or(("", 0), |(b, k)| (b.name.as_str(), k));
        format!("{prefix}_{name}[{k}]")
    };
    match p {
        ParamRef::Model { param, element } => {
            let p = &spec.params[param];
            if p.ty == Type::Scalar {
                p.name.clone()
            } else {
                format!("{}[{element}]", p.name)
            }
        }
        ParamRef::Noise { state } => per_state("q", state),
        ParamRef::Variance { measurement, row } => {
            format!("r_{}[{row}]", spec.measurements[measurement].name)
        }
        ParamRef::Gate { measurement } => format!("gate_{}", spec.measurements[measurement].name),
        ParamRef::Bound { measurement } => {
            format!("bound_{}", spec.measurements[measurement].name)
        }
        ParamRef::Floor { state } => per_state("floor", state),
        ParamRef::Ceiling { state } => per_state("ceiling", state),
        ParamRef::PredictionLimit => "prediction_limit".to_owned(),
    }
}

/// The whole pipeline with default lowering options: a checked spec's Rust module in
/// `precision`, rows corrected as `rank_one` says (what `generated/build.rs` writes).
pub fn rust_module(
    spec: &Estimator,
    precision: Precision,
    source_name: &str,
    rank_one: RankOneStyle,
) -> Result<String, EmitError> {
    let lf = LoweredFilter::new(spec);
    let ir = program::build(&lf, rank_one);
    let options = RustOptions {
        precision,
        source_name: source_name.to_owned(),
    };
    emit_rust(&lf, &ir, &options)
}

/// Everything a user chooses when generating a module (`estc gen`'s options, the build
/// API's `Config`); the default is `estc gen FILE` with no option.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct GenOptions {
    /// The scalar type; `None`: the spec's own `precision`.
    pub precision: Option<Precision>,
    /// How each row's rank-one covariance correction is written.
    pub rank_one: RankOneStyle,
    /// Parameters fixed at generation time and the `predict` strategy.
    pub lower: LowerOptions,
}

/// Why [`generate`] wrote no module.
#[derive(Debug)]
pub enum GenError {
    /// The options do not fit the spec (a fixed parameter it does not have, …).
    Options(String),
    /// The printer refused the module (a constant that does not fit the precision, …).
    Emit(EmitError),
}

impl fmt::Display for GenError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GenError::Options(e) => f.write_str(e),
            GenError::Emit(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for GenError {}

/// A checked spec's Rust module with `options`; `source_name` is the spec's name in the
/// header (see [`source_name`]). `estc gen` and `estc_build` both call this, so the same
/// options give the same bytes.
pub fn generate(
    spec: &Estimator,
    source_name: &str,
    options: &GenOptions,
) -> Result<String, GenError> {
    let lf = LoweredFilter::with_options(spec, &options.lower).map_err(GenError::Options)?;
    let ir = program::build(&lf, options.rank_one);
    let rust = RustOptions {
        precision: options.precision.unwrap_or(spec.precision),
        source_name: source_name.to_owned(),
    };
    emit_rust(&lf, &ir, &rust).map_err(GenError::Emit)
}

/// A checked spec's C header and source with `options` (prefix: the spec's name);
/// `source_name` as for [`generate`]. `estc gen --lang c` and `estc_build`'s C target
/// both call this, so the same options give the same bytes.
pub fn generate_c(
    spec: &Estimator,
    source_name: &str,
    options: &GenOptions,
) -> Result<CFiles, GenError> {
    let lf = LoweredFilter::with_options(spec, &options.lower).map_err(GenError::Options)?;
    let ir = program::build(&lf, options.rank_one);
    let c = COptions {
        precision: options.precision.unwrap_or(spec.precision),
        source_name: source_name.to_owned(),
        prefix: None,
    };
    emit_c(&lf, &ir, &c).map_err(GenError::Emit)
}

/// The header line of every generated file that names the spec's source by its hash:
/// `sha256 of the spec source: <first 16 hex digits> (…)`, so a file says which text of
/// the spec it came from (the file name alone does not).
pub fn source_hash_line(spec: &Estimator) -> String {
    format!(
        "sha256 of the spec source: {} (first 16 of 64 hex digits).",
        spec.source_hash.short()
    )
}

/// The name a spec file goes by in a generated module's header: its file name, so the
/// module does not depend on where the spec was compiled from.
pub fn source_name(spec_path: &Path) -> String {
    spec_path.file_name().map_or_else(
        || spec_path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}
