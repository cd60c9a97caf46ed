//! Printers: a filter's IR written out as source code, one printer per language. Rust
//! today ([`rust`]); a C99 printer sits beside it, reading the same IR.

pub mod rust;

pub use rust::{emit as emit_rust, EmitError, RustOptions};

use crate::lower::program::{self, RankOneStyle};
use crate::lower::LoweredFilter;
use estimator_spec::model::{Estimator, Precision};

/// The whole pipeline with default lowering options: a checked spec's Rust module in
/// `precision`, rows corrected as `rank_one` says (what `generated/build.rs` and
/// `estc gen` write).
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
