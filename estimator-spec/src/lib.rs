//! The estimator spec language: a small declarative description of a Kalman filter
//! (states, process model, sensor models, noises), its parser, its validation with
//! precise diagnostics, and the checked [`model::Estimator`] every later stage consumes.
//!
//! This crate does not depend on the code generator.

pub mod ast;
pub mod diag;
pub mod eval;
pub mod model;
pub mod parse;

pub use diag::{Diagnostic, Diagnostics};
