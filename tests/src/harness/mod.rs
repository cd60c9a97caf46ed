//! Test harness for the generated filters: a uniform, `f64`-facing view of every generated
//! module ([`GeneratedFilter`], implemented per module by [`generated_adapter!`]), random
//! equivalence cases restricted to the generated covariance pattern ([`cases`]), and the
//! error measures of the comparisons ([`compare`]).
//!
//! The `generated` crate is only a dev-dependency of this crate, so the adapters are
//! instantiated inside the integration tests (the macro names `::generated::…` paths that
//! resolve there).

pub mod adapter;
pub mod cases;
pub mod compare;

pub use adapter::{GeneratedFilter, Rejection};
pub use cases::{CovPattern, EquivCase, RowRef};
pub use compare::{Deviation, Tolerance};
