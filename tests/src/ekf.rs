//! The reference filter's state and its prediction step.

use estimator_spec::eval::EvalError;
use estimator_spec::model::{Estimator, NoiseKind};
use nalgebra::{DMatrix, DVector};

use crate::jacobian::{process_jacobian, Linearization};

/// How the covariance is updated after a measurement.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum UpdateForm {
    /// `P ← (I − K H) P (I − K H)ᵀ + K R Kᵀ`: symmetric and positive for any gain.
    #[default]
    Joseph,
    /// `P ← P − K H P`: the report's form, equal to Joseph's for the optimal gain.
    Plain,
}

/// A dense textbook EKF over a checked estimator.
#[derive(Clone, Debug)]
pub struct ReferenceEkf {
    pub model: Estimator,
    pub x: DVector<f64>,
    pub p: DMatrix<f64>,
    /// Flat parameter vector (declaration order, row-major).
    pub params: Vec<f64>,
    /// Inputs seen by measurement models (flat, declaration order; zeros initially).
    /// `predict` takes its inputs as an argument and leaves this alone.
    pub inputs: Vec<f64>,
    /// Covariance update of `update_scalar` and `update_vector`.
    pub form: UpdateForm,
    /// Inhibited (frozen) states: `update_scalar` zeroes their gain and updates P with
    /// that sub-optimal gain in Joseph form, whatever `form` says.
    pub inhibit: Vec<bool>,
    /// Inside [`with_deferred_reset`](Self::with_deferred_reset): the sum of the
    /// corrections applied so far, whose error-state reset is still to be done.
    deferred: Option<DVector<f64>>,
}

impl ReferenceEkf {
    /// x and P from the spec's `init` / `init_var` (P diagonal), parameters at their defaults.
    pub fn new(model: Estimator) -> Self {
        let x = DVector::from_vec(model.initial_state());
        let p = DMatrix::from_diagonal(&DVector::from_vec(model.initial_variance()));
        let params = model.default_params();
        let inputs = vec![0.0; model.input_len()];
        let inhibit = vec![false; model.state_len()];
        ReferenceEkf {
            model,
            x,
            p,
            params,
            inputs,
            form: UpdateForm::Joseph,
            inhibit,
            deferred: None,
        }
    }

    /// Runs `rows` (scalar updates, one after the other) with the error-state reset of P
    /// deferred to the end and done once, by the sum of the accepted rows' δθ: the
    /// semantics of a vector update whose rows correct an error-state quaternion. Each
    /// row's gain then sees P as the earlier rows corrected it, not reset. Without
    /// error-state quaternions, the same as running `rows`.
    pub fn with_deferred_reset<R>(&mut self, rows: impl FnOnce(&mut Self) -> R) -> R {
        self.deferred = Some(DVector::zeros(self.state_len()));
        let out = rows(self);
        if let Some(sum) = self.deferred.take() {
            let blocks = crate::manifold::error_blocks(&self.model);
            crate::manifold::reset(&mut self.p, &sum, &blocks);
        }
        out
    }

    pub fn state_len(&self) -> usize {
        self.x.len()
    }

    /// Index of the measurement called `name`.
    pub fn measurement_index(&self, name: &str) -> Option<usize> {
        self.model.measurements.iter().position(|m| m.name == name)
    }

    /// The discrete process noise `Qd` (diagonal): `dt·Qc` for a density, the value itself
    /// for a variance, zero for blocks without noise.
    pub fn process_noise(&self, dt: f64) -> DMatrix<f64> {
        let mut q = DVector::zeros(self.state_len());
        for block in &self.model.states {
            if let Some(noise) = &block.noise {
                let scale = match noise.kind {
                    NoiseKind::Density => dt,
                    NoiseKind::Variance => 1.0,
                };
                for (i, v) in noise.values.iter().enumerate() {
                    if let Some(slot) = q.get_mut(block.offset + i) {
                        *slot = scale * v;
                    }
                }
            }
        }
        for o in crate::manifold::error_blocks(&self.model) {
            q[o] = 0.0;
        }
        DMatrix::from_diagonal(&q)
    }

    /// The process Jacobian `F = ∂f/∂x` at the current state.
    pub fn process_jacobian(&self, dt: f64, inputs: &[f64]) -> Result<DMatrix<f64>, EvalError> {
        Ok(self.linearize_process(dt, inputs)?.jacobian)
    }

    /// `f(x)` and F (on the tangent space of the error-state quaternions, if any).
    fn linearize_process(&self, dt: f64, inputs: &[f64]) -> Result<Linearization, EvalError> {
        let (x, params) = (self.x.as_slice(), &self.params);
        if self.model.states.iter().any(|s| s.error_state) {
            crate::manifold::process_jacobian(&self.model, x, params, inputs, dt)
        } else {
            process_jacobian(&self.model, x, params, inputs, dt)
        }
    }

    /// `x ← x ⊕ δ` after a correction, then P reset (error-state quaternions; plain
    /// `x += δ` otherwise).
    pub(crate) fn apply_correction(&mut self, dx: &DVector<f64>) {
        let blocks = crate::manifold::error_blocks(&self.model);
        if blocks.is_empty() {
            self.x += dx;
            return;
        }
        crate::manifold::correct(&mut self.x, dx, &blocks);
        match &mut self.deferred {
            Some(sum) => *sum += dx,
            None => crate::manifold::reset(&mut self.p, dx, &blocks),
        }
    }

    /// `x ← f(x)`, `P ← F P Fᵀ + Qd` with F at the prior state (on the tangent space of
    /// error-state quaternions: [`crate::manifold`]), then every block with
    /// `renormalize` is scaled to unit norm (x only: P is left as propagated, which is what
    /// the generated code does too). On error nothing changes.
    pub fn predict(&mut self, dt: f64, inputs: &[f64]) -> Result<(), EvalError> {
        let lin = self.linearize_process(dt, inputs)?;
        let f = lin.jacobian;
        self.p = &f * &self.p * f.transpose() + self.process_noise(dt);
        self.x = lin.value;
        self.renormalize();
        Ok(())
    }

    /// Scales every block with `renormalize == true` to unit Euclidean norm. A block whose
    /// norm is zero or not finite is left as it is (there is no direction to keep).
    pub fn renormalize(&mut self) {
        for block in &self.model.states {
            if !block.renormalize {
                continue;
            }
            let range = block.offset..block.offset + block.len();
            if range.end > self.x.len() {
                continue;
            }
            let norm = self.x.rows_range(range.clone()).norm();
            if norm.is_finite() && norm > 0.0 {
                for i in range {
                    self.x[i] /= norm;
                }
            }
        }
    }
}
