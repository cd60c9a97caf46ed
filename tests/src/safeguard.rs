//! The covariance safeguards a spec asks for (`floor`, `ceiling` in a state block,
//! `prediction_limit` in its process), applied by [`ReferenceEkf::predict`] on the dense
//! P from their definitions, written independently of the generated statements
//! (`codegen::lower::program::safeguard`):
//!
//! 1. the prediction limit: the seconds predicted since the last accepted update add up;
//!    past the limit they restart, [`ReferenceEkf::resets`] counts one, and every state
//!    whose variance is not within `[0, initial variance]` gets row and column i of P
//!    zeroed and `P_ii` = its initial variance;
//! 2. the floors: `P ← P + F`, `F = diag(max(floor_i − P_ii, 0))`;
//! 3. the ceilings: `P ← D P D`, `D = diag(√(ceiling_i / P_ii))` where a finite `P_ii`
//!    exceeds its ceiling (1 elsewhere), then those `P_ii` set to their ceilings exactly.
//!
//! An error-state quaternion's `q_0` has no covariance and is skipped.

use nalgebra::{DMatrix, DVector};

use crate::ekf::ReferenceEkf;

impl ReferenceEkf {
    /// The safeguards after a prediction over `dt`.
    pub(crate) fn safeguard(&mut self, dt: f64) {
        if let Some(limit) = self.model.process.prediction_limit {
            self.since += dt;
            if self.since > limit {
                self.since = 0.0;
                self.resets += 1;
                self.reset_uncertain();
            }
        }
        self.floor_and_ceiling();
    }

    /// The states with a covariance.
    fn covaried(&self) -> Vec<usize> {
        let skip = crate::manifold::error_blocks(&self.model);
        (0..self.state_len())
            .filter(|i| !skip.contains(i))
            .collect()
    }

    fn reset_uncertain(&mut self) {
        let initial = self.model.initial_variance();
        for i in self.covaried() {
            let p = self.p[(i, i)];
            if !(0.0..=initial[i]).contains(&p) {
                self.p.row_mut(i).fill(0.0);
                self.p.column_mut(i).fill(0.0);
                self.p[(i, i)] = initial[i];
            }
        }
    }

    fn floor_and_ceiling(&mut self) {
        let n = self.state_len();
        let (mut floor, mut ceiling) = (vec![0.0; n], vec![f64::INFINITY; n]);
        for b in &self.model.states {
            let range = b.offset..b.offset + b.len();
            if let Some(f) = &b.floor {
                floor[range.clone()].copy_from_slice(f);
            }
            if let Some(c) = &b.ceiling {
                ceiling[range].copy_from_slice(c);
            }
        }
        let covaried = self.covaried();
        let mut raise = DVector::zeros(n);
        for &i in &covaried {
            raise[i] = (floor[i] - self.p[(i, i)]).max(0.0);
        }
        self.p += DMatrix::from_diagonal(&raise);
        let mut d = DVector::from_element(n, 1.0);
        let capped: Vec<usize> = covaried
            .into_iter()
            .filter(|&i| self.p[(i, i)].is_finite() && self.p[(i, i)] > ceiling[i])
            .collect();
        for &i in &capped {
            d[i] = (ceiling[i] / self.p[(i, i)]).sqrt();
        }
        let d = DMatrix::from_diagonal(&d);
        self.p = &d * &self.p * &d;
        for &i in &capped {
            self.p[(i, i)] = ceiling[i];
        }
    }
}
