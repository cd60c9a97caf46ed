//! Printers: a filter's IR written out as source code, one printer per language: Rust
//! ([`rust`]) and C99 ([`c`]), reading the same IR.

pub mod c;
pub mod rust;

pub use c::{emit as emit_c, CFiles, COptions};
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
