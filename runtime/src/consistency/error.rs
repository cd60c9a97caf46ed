//! The estimation error against the truth and its covariance, for the NEES.
//!
//! A plain state element's error is `x̂ − x` (its truth column of the same name). A unit
//! quaternion has 4 components and 3 degrees of freedom: its error is the **attitude
//! error as a rotation vector**, `δθ = 2 · vec(q⊗* ⊗ q̂)` with the sign of the error
//! quaternion made positive (`q̂` aligned with the truth), which for small errors is
//! (roll, pitch, yaw) of the error rotation ([`crate::compare::attitude_error`]). It is
//! linear in `q̂`, `δθ = J q̂` with `J = ±2 · rows 1–3 of L(q*)` (`L(a) b = a ⊗ b`), so
//! the covariance maps exactly through the same tangent-space Jacobian:
//! `P_δθ = J P_qq Jᵀ` (and `J P_q,x` for the cross-covariances). `J q = 0`: the norm
//! direction, which the filter's 4×4 block carries but no rotation does, drops out.
//! An error-state quaternion (`error_state = true;`) has no 4×4 block: its P holds the
//! rotation error δθ itself at the indices of `q_1..q_3` (`q_true = q̂ ⊗ exp(δθ/2)`, so
//! the error above is `−δθ` to first order, and so is every plain element's `x̂ − x` of
//! the filter's `δx`): the map is the identity on those three indices.
//! Elements without a truth column are left out (marginalised: their rows and columns
//! of P are not used).

use nalgebra::{DMatrix, DVector};

use crate::filter::DynFilter;
use crate::log::Table;

/// One block of the error vector.
#[derive(Clone, Debug, PartialEq)]
pub enum Part {
    /// State element `state` against truth column `truth`.
    Plain { state: usize, truth: usize },
    /// The quaternion at state `offset..offset + 4` against truth columns `truth`;
    /// `error_state`: its covariance is δθ's, at `offset + 1..offset + 4`.
    Attitude {
        offset: usize,
        truth: [usize; 4],
        error_state: bool,
    },
}

impl Part {
    fn dof(&self) -> usize {
        match self {
            Part::Plain { .. } => 1,
            Part::Attitude { .. } => 3,
        }
    }
}

/// The error map of a filter against a truth table.
#[derive(Clone, Debug, PartialEq)]
pub struct ErrorMap {
    pub parts: Vec<Part>,
}

impl ErrorMap {
    /// Every state element of `f` with a truth column; a quaternion block as one
    /// attitude part (when the truth has its four columns).
    pub fn new(f: &dyn DynFilter, truth: &Table) -> Self {
        let names = f.state_names();
        let quats = f.quaternion_blocks().to_vec();
        let error_state = crate::filter::error_state_blocks(f);
        let mut parts = Vec::new();
        let mut i = 0;
        while i < names.len() {
            if let Some(&(o, 4)) = quats.iter().find(|(o, _)| *o == i) {
                let cols: Option<Vec<usize>> = (o..o + 4).map(|k| truth.column(names[k])).collect();
                if let Some(c) = cols {
                    parts.push(Part::Attitude {
                        offset: o,
                        truth: [c[0], c[1], c[2], c[3]],
                        error_state: error_state.contains(&o),
                    });
                }
                i += 4;
                continue;
            }
            if let Some(c) = truth.column(names[i]) {
                parts.push(Part::Plain { state: i, truth: c });
            }
            i += 1;
        }
        ErrorMap { parts }
    }

    /// Degrees of freedom of the error vector.
    pub fn dof(&self) -> usize {
        self.parts.iter().map(Part::dof).sum()
    }

    /// The error vector and its linear map from the state (rows of `T`, sparse: state
    /// indices and weights), for state `x` against the truth values `truth(column)`.
    fn linearise(&self, x: &[f64], truth: &dyn Fn(usize) -> f64) -> (Vec<f64>, Vec<Row>) {
        let (mut e, mut rows) = (Vec::new(), Vec::new());
        for p in &self.parts {
            match *p {
                Part::Plain { state, truth: c } => {
                    e.push(x.get(state).copied().unwrap_or(f64::NAN) - truth(c));
                    rows.push(vec![(state, 1.0)]);
                }
                Part::Attitude {
                    offset,
                    truth: c,
                    error_state,
                } => {
                    let qt = c.map(truth);
                    let qe: Vec<f64> = (0..4)
                        .map(|k| x.get(offset + k).copied().unwrap_or(f64::NAN))
                        .collect();
                    let jac = tangent_jacobian(qt, [qe[0], qe[1], qe[2], qe[3]]);
                    for (axis, j) in jac.into_iter().enumerate() {
                        e.push((0..4).map(|k| j[k] * qe[k]).sum());
                        rows.push(if error_state {
                            vec![(offset + 1 + axis, 1.0)]
                        } else {
                            (0..4).map(|k| (offset + k, j[k])).collect()
                        });
                    }
                }
            }
        }
        (e, rows)
    }

    /// The error and its covariance `T P Tᵀ` for state `x`, covariance entries `p(i, j)`
    /// and truth values `truth(column)`.
    pub fn error(
        &self,
        x: &[f64],
        p: &dyn Fn(usize, usize) -> f64,
        truth: &dyn Fn(usize) -> f64,
    ) -> (DVector<f64>, DMatrix<f64>) {
        let (e, rows) = self.linearise(x, truth);
        let m = e.len();
        let cov = DMatrix::from_fn(m, m, |a, b| {
            rows[a]
                .iter()
                .flat_map(|&(i, wi)| rows[b].iter().map(move |&(j, wj)| wi * wj * p(i, j)))
                .sum()
        });
        (DVector::from_vec(e), cov)
    }

    /// The state's error against the truth at time `t` (interpolated).
    pub fn error_of(
        &self,
        f: &dyn DynFilter,
        truth: &Table,
        t: f64,
    ) -> (DVector<f64>, DMatrix<f64>) {
        let at = |c: usize| truth.at(c, t).unwrap_or(f64::NAN);
        self.error(f.state(), &|i, j| f.covariance_entry(i, j), &at)
    }
}

/// A row of the error's linear map: (state index, weight).
type Row = Vec<(usize, f64)>;

/// `J` with `δθ = J q̂`: `2 · rows 1–3 of L(q*)` for the truth `q`, negated when the
/// error quaternion's scalar part `q · q̂` is negative (the estimate's sign aligned).
pub fn tangent_jacobian(q: [f64; 4], estimate: [f64; 4]) -> [[f64; 4]; 3] {
    let [t0, t1, t2, t3] = q;
    let dot: f64 = (0..4).map(|k| q[k] * estimate[k]).sum();
    let s = if dot < 0.0 { -2.0 } else { 2.0 };
    [[-t1, t0, t3, -t2], [-t2, -t3, t0, t1], [-t3, t2, -t1, t0]].map(|r| r.map(|v| s * v))
}

/// `eᵀ C⁻¹ e` by a Cholesky factorisation; `NaN` when `C` is not positive definite or
/// a value is not finite.
pub fn mahalanobis(e: &DVector<f64>, c: DMatrix<f64>) -> f64 {
    if e.iter().chain(c.iter()).any(|v| !v.is_finite()) {
        return f64::NAN;
    }
    match c.cholesky() {
        Some(ch) => e.dot(&ch.solve(e)),
        None => f64::NAN,
    }
}
