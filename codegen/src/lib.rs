//! The estimator compiler: the symbolic layer ([`sym`]), the lowering of a checked spec to
//! scalar-update programs, and the emitters. Its command line is the `estc` crate.

pub mod elaborate;
pub mod emit;
pub mod interp;
pub mod ir;
pub mod lower;
pub mod report;
pub mod sym;
