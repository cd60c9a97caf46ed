//! The numeric evaluator of checked specs: a direct tree-walking interpreter of
//! [`model::Expr`](crate::model::Expr), generic over the scalar type.
//!
//! It is deliberately independent of the code generator's symbolic layer: the dense
//! reference EKF (crate `estimator-tests`) evaluates the process and measurement models
//! through it, with `f64` for values and with dual numbers (feature `dual`) for exact
//! Jacobians, and so checks the generated code against an independent path.
//!
//! Flat vectors follow the model's layouts: the state `x` in state-vector order (block
//! offsets), parameters in declaration order, inputs likewise, matrices row-major.
//!
//! Evaluation never panics: malformed models (out-of-range indices, shapes that disagree
//! with the shape rules of [`model`](crate::model)) and wrong vector lengths are reported
//! as [`EvalError`].

mod error;
mod interp;
mod ops;
mod real;
mod tensor;
#[cfg(test)]
mod tests;

pub use error::EvalError;
pub use real::Real;
pub use tensor::Tensor;

use crate::model::Estimator;
use interp::Context;

impl Estimator {
    /// One step of the process model, `x⁺ = f(x)`: every block with a transition takes its
    /// equation's value, the others keep theirs. No renormalisation is done here.
    pub fn eval_process<T: Real>(
        &self,
        x: &[T],
        params: &[T],
        inputs: &[T],
        dt: T,
    ) -> Result<Vec<T>, EvalError> {
        let mut ctx = Context::new(self, x, params, inputs, dt)?;
        ctx.eval_lets(&self.process.lets)?;
        let mut next = x.to_vec();
        for tr in &self.process.transitions {
            let block = self.states.get(tr.state).ok_or(EvalError::UnknownIndex {
                what: "state",
                index: tr.state,
            })?;
            let value = ctx.eval(&tr.value)?;
            if value.shape() != block.ty.shape() {
                return Err(EvalError::ShapeMismatch {
                    context: format!("transition of state `{}`", block.name),
                    expected: block.ty.shape(),
                    found: value.shape(),
                });
            }
            let slot = next
                .get_mut(block.offset..block.offset + block.len())
                .ok_or(EvalError::UnknownIndex {
                    what: "state offset",
                    index: block.offset,
                })?;
            slot.copy_from_slice(value.data());
        }
        Ok(next)
    }

    /// The predicted measurement `h(x)` of measurement `m` (an index into
    /// [`Estimator::measurements`]), one value per row. The sample period, if the model
    /// uses it, has its nominal value [`Period::default`](crate::model::Period).
    pub fn eval_measurement<T: Real>(
        &self,
        m: usize,
        x: &[T],
        params: &[T],
        inputs: &[T],
    ) -> Result<Vec<T>, EvalError> {
        let meas = self.measurements.get(m).ok_or(EvalError::UnknownIndex {
            what: "measurement",
            index: m,
        })?;
        let dt = T::from_f64(self.period.default);
        let mut ctx = Context::new(self, x, params, inputs, dt)?;
        ctx.eval_lets(&meas.lets)?;
        let value = ctx.eval(&meas.model)?;
        if value.shape() != meas.ty.shape() {
            return Err(EvalError::ShapeMismatch {
                context: format!("model of measurement `{}`", meas.name),
                expected: meas.ty.shape(),
                found: value.shape(),
            });
        }
        Ok(value.into_data())
    }
}
