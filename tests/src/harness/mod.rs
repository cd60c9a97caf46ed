//! Test harness for the generated filters, written over `estimator_core::Filter` so that
//! every test is generic over `F: Filter + Clone` and instantiated for every spec and
//! precision with `generated::{f64,f32}::<name>::Filter` (through
//! `generated::for_each_filter!`): any filter seen through `f64` values ([`view`]), random
//! equivalence cases restricted to the filter's covariance pattern ([`cases`]), the
//! error measures of the comparisons ([`compare`]), and two filters of one spec run side
//! by side and compared bit for bit ([`lockstep`]).
//!
//! The `generated` crate is only a dev-dependency of this crate: the harness names no
//! generated module, the integration tests instantiate it.

pub mod cases;
pub mod compare;
pub mod lockstep;
pub mod view;

pub use cases::{CovPattern, EquivCase, RowRef};
pub use compare::{Deviation, Tolerance};
pub use view::Verdict;
