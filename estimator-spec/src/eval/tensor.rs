//! Values of the evaluator: a shape and its elements, row-major.

use crate::model::Shape;

use super::{EvalError, Real};

/// A scalar, vector or matrix value, elements row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Tensor<T> {
    shape: Shape,
    data: Vec<T>,
}

impl<T: Real> Tensor<T> {
    /// A value of `shape`; fails when `data` does not have `shape.len()` elements.
    pub fn new(shape: Shape, data: Vec<T>) -> Result<Self, EvalError> {
        if data.len() != shape.len() {
            return Err(EvalError::Length {
                what: "tensor",
                expected: shape.len(),
                found: data.len(),
            });
        }
        Ok(Tensor { shape, data })
    }

    pub fn scalar(v: T) -> Self {
        Tensor {
            shape: Shape::Scalar,
            data: vec![v],
        }
    }

    /// Builds a value whose length is known to match (internal constructors).
    pub(crate) fn from_parts(shape: Shape, data: Vec<T>) -> Self {
        debug_assert_eq!(shape.len(), data.len());
        Tensor { shape, data }
    }

    pub fn shape(&self) -> Shape {
        self.shape
    }

    pub fn data(&self) -> &[T] {
        &self.data
    }

    pub fn into_data(self) -> Vec<T> {
        self.data
    }

    /// The single element of a scalar.
    pub fn as_scalar(&self) -> Option<T> {
        match self.shape {
            Shape::Scalar => self.data.first().copied(),
            _ => None,
        }
    }

    /// Applies `f` to every element, keeping the shape.
    pub fn map(&self, f: impl Fn(T) -> T) -> Self {
        Tensor {
            shape: self.shape,
            data: self.data.iter().map(|&v| f(v)).collect(),
        }
    }
}
