//! The estimator compiler: the symbolic layer ([`sym`]), the lowering of a checked spec to
//! scalar-update programs, and the emitters. The `estc` binary is its command line.

pub mod elaborate;
pub mod emit;
pub mod lower;
pub mod report;
pub mod sym;
