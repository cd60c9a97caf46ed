//! Error measures of the equivalence tests.
//!
//! The relative error of an entry is `|a − b| / max(|b|, scale)` with a per-entry scale
//! that bounds the magnitude of the terms the entry is computed from, so that an entry
//! that is small only because of cancellation is not held to a relative accuracy that no
//! evaluation order could give, while a small-variance block (1e-3 next to 100) is still
//! held to its own magnitude rather than the matrix's largest entry:
//! - covariance entry (i, j): `scale = max over the given covariances C of √(C_ii C_jj)`.
//!   By Cauchy–Schwarz `|C_ij| ≤ √(C_ii C_jj)` for any covariance; the terms of the scalar
//!   update `P_ij − u_i u_j / s` are bounded by `√(P_ii P_jj)` of the prior (since
//!   `u_i² / s ≤ P_ii`), those of `F P Fᵀ` by the diagonals of prior and posterior.
//! - state element i: `scale = max(|x_i| over the given states, √P_ii over the given
//!   covariances)`: a prediction's terms are bounded by prior and posterior (e.g.
//!   `|Te·v| ≤ |r| + |r⁺|`), an update's correction `K_i ν` by `√P_ii·|ν|/√s`, and the
//!   measurements of the tests have `|ν| ≤ √s`.

use estimator_core::Filter;
use nalgebra::{DMatrix, DVector};

use super::cases::{CovPattern, EquivCase};
use super::view;
use crate::ReferenceEkf;

/// The largest relative error found, and where.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Deviation {
    pub max_rel: f64,
    pub at: String,
}

/// A bound on [`Deviation::max_rel`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance(pub f64);

impl Deviation {
    fn record(&mut self, got: f64, want: f64, scale: f64, at: impl FnOnce() -> String) {
        // Equal values are exact whatever the scale (0/0 would be NaN).
        let err = if got == want {
            0.0
        } else {
            (got - want).abs() / want.abs().max(scale)
        };
        // A NaN error always replaces the record (and then stays: nothing exceeds it).
        if err.is_nan() || err > self.max_rel {
            self.max_rel = err;
            self.at = format!("{} (got {got:e}, want {want:e}, scale {scale:e})", at());
        }
    }

    /// The worse of two deviations.
    pub fn max(self, other: Deviation) -> Deviation {
        if other.max_rel.is_nan() || other.max_rel > self.max_rel {
            other
        } else {
            self
        }
    }

    /// Whether the deviation is within `tol` (a NaN never is).
    pub fn within(&self, tol: Tolerance) -> bool {
        self.max_rel <= tol.0
    }

    /// Panics, naming `what`, the error and where it is, unless within `tol`.
    #[track_caller]
    pub fn assert_within(&self, tol: Tolerance, what: &str) {
        assert!(
            self.within(tol),
            "{what}: relative error {:e} at {}",
            self.max_rel,
            self.at
        );
    }
}

/// Relative deviation of a filter's state `got` from the reference `want`.
pub fn state_deviation(
    got: &[f64],
    want: &DVector<f64>,
    states: &[&DVector<f64>],
    covs: &[&DMatrix<f64>],
) -> Deviation {
    let mut d = Deviation::default();
    if got.len() != want.len() {
        d.max_rel = f64::INFINITY;
        d.at = format!("{} states, want {}", got.len(), want.len());
        return d;
    }
    for (i, (&g, &w)) in got.iter().zip(want.iter()).enumerate() {
        let scale = states
            .iter()
            .map(|x| x[i].abs())
            .chain(covs.iter().map(|p| p[(i, i)].abs().sqrt()))
            .fold(0.0, f64::max);
        d.record(g, w, scale, || format!("x[{i}]"));
    }
    d
}

/// Relative deviation of a filter's packed covariance `got` from the reference `want`,
/// against both triangles of `want`.
pub fn cov_deviation(
    got: &[f64],
    want: &DMatrix<f64>,
    covs: &[&DMatrix<f64>],
    pattern: &CovPattern,
) -> Deviation {
    let mut d = Deviation::default();
    if got.len() != pattern.len() || want.shape() != (pattern.n, pattern.n) {
        d.max_rel = f64::INFINITY;
        d.at = format!("{} slots for {} stored entries", got.len(), pattern.len());
        return d;
    }
    for (k, ((&i, &j), &g)) in pattern.row.iter().zip(&pattern.col).zip(got).enumerate() {
        let scale = covs
            .iter()
            .map(|p| (p[(i, i)] * p[(j, j)]).abs().sqrt())
            .fold(0.0, f64::max);
        d.record(g, want[(i, j)], scale, || format!("P[{i},{j}] (slot {k})"));
        d.record(g, want[(j, i)], scale, || format!("P[{j},{i}] (slot {k})"));
    }
    d
}

/// The worst deviation of a filter's state and packed covariance from the reference's
/// after the same step, each entry scaled by the case it started from and the reference it
/// ended at.
pub fn filter_deviation<F: Filter + ?Sized>(
    f: &F,
    reference: &ReferenceEkf,
    case: &EquivCase,
    pattern: &CovPattern,
) -> Deviation {
    let covs = [&case.p, &reference.p];
    state_deviation(
        &view::x_f64(f),
        &reference.x,
        &[&case.x, &reference.x],
        &covs,
    )
    .max(cov_deviation(&view::p_f64(f), &reference.p, &covs, pattern))
}
