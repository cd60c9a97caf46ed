//! Errors of the numeric evaluator.

use std::fmt;

use crate::model::Shape;

/// Why an expression could not be evaluated. A model produced by the checker never
/// raises these except [`EvalError::Length`] (wrong argument vectors).
#[derive(Clone, Debug, PartialEq)]
pub enum EvalError {
    /// A flat argument vector has the wrong length.
    Length {
        what: &'static str,
        expected: usize,
        found: usize,
    },
    /// An index into the model (state, parameter, input, local, measurement) is out of range.
    UnknownIndex { what: &'static str, index: usize },
    /// An operator or builtin was applied to operands of unsupported shapes.
    Operand {
        op: &'static str,
        shapes: Vec<Shape>,
    },
    /// An element index is out of range for the indexed value.
    OutOfRange { index: usize, shape: Shape },
    /// A computed value does not have the shape its node (or block) declares.
    ShapeMismatch {
        context: String,
        expected: Shape,
        found: Shape,
    },
}

impl fmt::Display for EvalError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EvalError::Length {
                what,
                expected,
                found,
            } => {
                write!(f, "{what} vector has {found} elements, expected {expected}")
            }
            EvalError::UnknownIndex { what, index } => write!(f, "unknown {what} index {index}"),
            EvalError::Operand { op, shapes } => {
                let shapes: Vec<String> = shapes.iter().map(ToString::to_string).collect();
                write!(f, "`{op}` does not apply to ({})", shapes.join(", "))
            }
            EvalError::OutOfRange { index, shape } => {
                write!(f, "index {index} out of range for a {shape}")
            }
            EvalError::ShapeMismatch {
                context,
                expected,
                found,
            } => {
                write!(f, "{context}: computed a {found}, expected a {expected}")
            }
        }
    }
}

impl std::error::Error for EvalError {}
