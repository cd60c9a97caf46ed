//! Measurement updates: the scalar update the generated code implements (one row at a
//! time, one division, rejection rules included) and the batch vector update.
//!
//! Rejection rules (checked in this order; x and P are left bit-identical on rejection):
//! 1. the measured value is not finite → [`Reject::NotFinite`];
//! 2. the innovation variance `s = H P Hᵀ + r` is not finite or `≤ 0` (vector form: `S`
//!    not finite or not positive definite) → [`Reject::BadInnovationVariance`];
//! 3. with a gate γ, `ν² > γ·s` → [`Reject::Gated`];
//! 4. with `health = true;`, a variance the correction would make negative →
//!    [`Reject::NegativeVariance`].
//!
//! After an accepted update, the correction is applied (`x += δ`; for an error-state
//! quaternion `q ← q ⊗ (1, δθ/2)` and P reset, [`crate::manifold`]) and blocks with
//! `renormalize` are scaled to unit norm (x only).

use std::fmt;

use estimator_spec::eval::EvalError;
use nalgebra::{DMatrix, DVector};

use crate::ekf::{ReferenceEkf, UpdateForm};
use crate::jacobian::{measurement_jacobian, Linearization};

/// The innovation of an accepted scalar update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Innovation {
    /// `ν = y − h(x)` at the prior state.
    pub nu: f64,
    /// `s = H P Hᵀ + r` at the prior state.
    pub s: f64,
}

/// Why an update was not applied.
#[derive(Clone, Debug, PartialEq)]
pub enum Reject {
    /// A measured value is NaN or infinite.
    NotFinite,
    /// `s` is not finite or not positive (`S` not positive definite).
    BadInnovationVariance,
    /// The innovation failed the gate: `ν² > γ·s`.
    Gated { nu: f64, s: f64 },
    /// The health check (`health = true;`): `(P Hᵀ)_i² / s > P_ii` for some state i.
    NegativeVariance,
    /// No such measurement or row, or arguments of the wrong size.
    Dimension(String),
    /// The measurement model could not be evaluated.
    Eval(EvalError),
}

impl fmt::Display for Reject {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Reject::NotFinite => write!(f, "measured value is not finite"),
            Reject::BadInnovationVariance => {
                write!(f, "innovation variance not finite or not positive")
            }
            Reject::Gated { nu, s } => write!(f, "innovation {nu} gated (s = {s})"),
            Reject::NegativeVariance => write!(f, "a variance would turn negative"),
            Reject::Dimension(what) => write!(f, "{what}"),
            Reject::Eval(e) => write!(f, "evaluation failed: {e}"),
        }
    }
}

impl std::error::Error for Reject {}

impl From<EvalError> for Reject {
    fn from(e: EvalError) -> Self {
        Reject::Eval(e)
    }
}

impl ReferenceEkf {
    /// `h(x)` and `H` of measurement `meas` at the current state and inputs.
    pub fn linearize_measurement(&self, meas: usize) -> Result<Linearization, Reject> {
        if meas >= self.model.measurements.len() {
            return Err(Reject::Dimension(format!("no measurement {meas}")));
        }
        let (x, params, inputs) = (self.x.as_slice(), &self.params, &self.inputs);
        if self.model.states.iter().any(|s| s.error_state) {
            return Ok(crate::manifold::measurement_jacobian(
                &self.model,
                meas,
                x,
                params,
                inputs,
            )?);
        }
        Ok(measurement_jacobian(&self.model, meas, x, params, inputs)?)
    }

    /// Fuses row `row` of measurement `meas` with value `y`, variance `r` and optional gate.
    pub fn update_scalar(
        &mut self,
        meas: usize,
        row: usize,
        y: f64,
        r: f64,
        gate: Option<f64>,
    ) -> Result<Innovation, Reject> {
        if !y.is_finite() {
            return Err(Reject::NotFinite);
        }
        let lin = self.linearize_measurement(meas)?;
        if row >= lin.value.len() {
            return Err(Reject::Dimension(format!(
                "measurement {meas} has no row {row}"
            )));
        }
        let h = lin.jacobian.rows(row, 1).into_owned();
        let ph = &self.p * h.transpose();
        let s = (&h * &ph)[(0, 0)] + r;
        if !s.is_finite() || s <= 0.0 {
            return Err(Reject::BadInnovationVariance);
        }
        let nu = y - lin.value[row];
        if let Some(g) = gate {
            if nu * nu > g * s {
                return Err(Reject::Gated { nu, s });
            }
        }
        let health = self.model.measurements[meas].health;
        if health && (0..ph.nrows()).any(|i| ph[i] * ph[i] / s > self.p[(i, i)]) {
            return Err(Reject::NegativeVariance);
        }
        let mut k = ph / s;
        if self.inhibit.iter().any(|&f| f) {
            // Frozen states get no gain; Joseph form keeps P that of the filter actually run.
            for (i, &frozen) in self.inhibit.iter().enumerate() {
                if frozen && i < k.len() {
                    k[i] = 0.0;
                }
            }
            let a = DMatrix::identity(self.x.len(), self.x.len()) - &k * &h;
            self.p = &a * &self.p * a.transpose() + &k * k.transpose() * r;
            self.apply_correction(&DVector::from_column_slice((&k * nu).as_slice()));
            self.renormalize();
            return Ok(Innovation { nu, s });
        }
        self.p = match self.form {
            UpdateForm::Joseph => {
                let a = DMatrix::identity(self.x.len(), self.x.len()) - &k * &h;
                &a * &self.p * a.transpose() + &k * k.transpose() * r
            }
            UpdateForm::Plain => &self.p - &k * (&h * &self.p),
        };
        self.apply_correction(&DVector::from_column_slice((&k * nu).as_slice()));
        self.renormalize();
        Ok(Innovation { nu, s })
    }

    /// [`update_scalar`](Self::update_scalar) with the spec's variance and default gate.
    pub fn fuse(&mut self, meas: usize, row: usize, y: f64) -> Result<Innovation, Reject> {
        let m = self
            .model
            .measurements
            .get(meas)
            .ok_or_else(|| Reject::Dimension(format!("no measurement {meas}")))?;
        let r = *m
            .variance
            .get(row)
            .ok_or_else(|| Reject::Dimension(format!("measurement {meas} has no row {row}")))?;
        let gate = m.gate;
        self.update_scalar(meas, row, y, r, gate)
    }

    /// The batch update of all rows of `meas` at once: `K = P Hᵀ (H P Hᵀ + R)⁻¹` (by
    /// Cholesky), then the configured covariance form. Returns the innovations `y − h(x)`.
    pub fn update_vector(
        &mut self,
        meas: usize,
        ys: &[f64],
        r: &DMatrix<f64>,
    ) -> Result<DVector<f64>, Reject> {
        if ys.iter().any(|y| !y.is_finite()) {
            return Err(Reject::NotFinite);
        }
        let lin = self.linearize_measurement(meas)?;
        let m = lin.value.len();
        if ys.len() != m || r.shape() != (m, m) {
            return Err(Reject::Dimension(format!(
                "measurement {meas} has {m} rows"
            )));
        }
        let h = &lin.jacobian;
        let s = h * &self.p * h.transpose() + r;
        if s.iter().any(|v| !v.is_finite()) {
            return Err(Reject::BadInnovationVariance);
        }
        let chol = s.cholesky().ok_or(Reject::BadInnovationVariance)?;
        // K = P Hᵀ S⁻¹, i.e. Kᵀ = S⁻¹ H Pᵀ (S symmetric).
        let k = chol.solve(&(h * self.p.transpose())).transpose();
        let nu = DVector::from_column_slice(ys) - &lin.value;
        self.p = match self.form {
            UpdateForm::Joseph => {
                let a = DMatrix::identity(self.x.len(), self.x.len()) - &k * h;
                &a * &self.p * a.transpose() + &k * r * k.transpose()
            }
            UpdateForm::Plain => &self.p - &k * (h * &self.p),
        };
        self.apply_correction(&(&k * &nu));
        self.renormalize();
        Ok(nu)
    }

    /// [`update_vector`](Self::update_vector) with the spec's diagonal R.
    pub fn fuse_vector(&mut self, meas: usize, ys: &[f64]) -> Result<DVector<f64>, Reject> {
        let m = self
            .model
            .measurements
            .get(meas)
            .ok_or_else(|| Reject::Dimension(format!("no measurement {meas}")))?;
        let r = DMatrix::from_diagonal(&DVector::from_column_slice(&m.variance));
        self.update_vector(meas, ys, &r)
    }
}
