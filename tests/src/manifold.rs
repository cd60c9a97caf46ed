//! The reference's error-state quaternions, written from the textbook definitions and
//! independent of `codegen`'s derivation: the state lives on `ℝᵏ × S³`, perturbed by
//! `x ⊞ δ` (`q ⊗ Exp(δθ)`, `Exp(φ) = (cos |φ|/2, sin |φ|/2 · φ/|φ|)`, the other states
//! additively) and compared by `y ⊟ x` (`Log(conj(q_x) ⊗ q_y)`). Jacobians are taken by
//! dual numbers through those maps, one tangent direction at a time:
//! `F[:, j] = ∂/∂t (f(x ⊞ t eⱼ) ⊟ f(x))`, `H[:, j] = ∂/∂t h(x ⊞ t eⱼ)` at `t = 0`. `Log`
//! is taken in its small-angle form `2 v / w` (v the vector part, w the scalar), whose
//! derivative at the identity is the logarithm's and which does not care about the
//! quaternions' norms. The tangent vector of block `q` at offset `o` sits at indices
//! `o+1..o+4`; index `o` has no covariance (its row and column of F, H and P are zero).
//!
//! The filter's correction (the compiler's documented choice, reproduced here):
//! `q ← q ⊗ (1, δθ/2)` (renormalised afterwards), then `P ← G P Gᵀ` with
//! `G = I − [δθ/2]×` on the block (Solà, "Quaternion kinematics for the error-state
//! Kalman filter", eq. 287).

use estimator_spec::eval::EvalError;
use estimator_spec::model::Estimator;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use std::ops::{Add, Mul, Sub};

use num_dual::{Dual64, DualNum};

use crate::jacobian::Linearization;

/// Offsets of the error-state quaternion blocks.
pub fn error_blocks(model: &Estimator) -> Vec<usize> {
    model
        .states
        .iter()
        .filter(|s| s.error_state)
        .map(|s| s.offset)
        .collect()
}

fn qmul<T>(a: [T; 4], b: [T; 4]) -> [T; 4]
where
    T: Copy + Add<Output = T> + Sub<Output = T> + Mul<Output = T>,
{
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

fn block<T: Copy>(x: &[T], o: usize) -> [T; 4] {
    [x[o], x[o + 1], x[o + 2], x[o + 3]]
}

fn dual(v: &[f64]) -> Vec<Dual64> {
    v.iter().map(|&a| Dual64::from_re(a)).collect()
}

/// `x ⊞ t eⱼ` in duals (`t` the dual unit): additive outside the quaternions, `q ⊗ Exp(t e_l)`
/// for the tangent index `o+1+l`; `None` for an index with no covariance.
fn perturbed(x: &[f64], blocks: &[usize], j: usize) -> Option<Vec<Dual64>> {
    let mut xd = dual(x);
    match blocks.iter().find(|&&o| (o..o + 4).contains(&j)) {
        None => xd[j] = Dual64::new(x[j], 1.0),
        Some(&o) if j == o => return None,
        Some(&o) => {
            let t = Dual64::new(0.0, 1.0);
            let half = t * 0.5;
            let mut e = [
                half.cos(),
                Dual64::from_re(0.0),
                Dual64::from_re(0.0),
                Dual64::from_re(0.0),
            ];
            e[j - o] = half.sin();
            let q = qmul(block(&xd, o), e);
            xd[o..o + 4].copy_from_slice(&q);
        }
    }
    Some(xd)
}

/// `∂/∂t (y(t) ⊟ ŷ)` for a state-shaped `y`: additive derivatives, and `2 v/w` of
/// `conj(q̂) ⊗ q(t)` for each block (index `o` zero).
fn tangent_of(y: &[Dual64], value: &[f64], blocks: &[usize]) -> Vec<f64> {
    let mut out: Vec<f64> = y.iter().map(|d| d.eps).collect();
    for &o in blocks {
        let qh = block(value, o);
        let c = [qh[0], -qh[1], -qh[2], -qh[3]].map(Dual64::from_re);
        let d = qmul(c, block(y, o));
        out[o] = 0.0;
        for l in 0..3 {
            out[o + 1 + l] = (d[l + 1] * 2.0 / d[0]).eps;
        }
    }
    out
}

/// `f(x)` (before renormalisation) and F on the tangent space.
pub fn process_jacobian(
    model: &Estimator,
    x: &[f64],
    params: &[f64],
    inputs: &[f64],
    dt: f64,
) -> Result<Linearization, EvalError> {
    let blocks = error_blocks(model);
    let value = model.eval_process(x, params, inputs, dt)?;
    let (pd, ud, dtd) = (dual(params), dual(inputs), Dual64::from_re(dt));
    let n = x.len();
    let mut jacobian = DMatrix::zeros(n, n);
    for j in 0..n {
        let Some(xd) = perturbed(x, &blocks, j) else {
            continue;
        };
        let y = model.eval_process(&xd, &pd, &ud, dtd)?;
        for (i, d) in tangent_of(&y, &value, &blocks).into_iter().enumerate() {
            jacobian[(i, j)] = d;
        }
    }
    Ok(Linearization {
        value: DVector::from_vec(value),
        jacobian,
    })
}

/// `h(x)` and H on the tangent space.
pub fn measurement_jacobian(
    model: &Estimator,
    meas: usize,
    x: &[f64],
    params: &[f64],
    inputs: &[f64],
) -> Result<Linearization, EvalError> {
    let blocks = error_blocks(model);
    let value = model.eval_measurement(meas, x, params, inputs)?;
    let (pd, ud) = (dual(params), dual(inputs));
    let n = x.len();
    let mut jacobian = DMatrix::zeros(value.len(), n);
    for j in 0..n {
        let Some(xd) = perturbed(x, &blocks, j) else {
            continue;
        };
        let y = model.eval_measurement(meas, &xd, &pd, &ud)?;
        for (i, d) in y.iter().enumerate() {
            jacobian[(i, j)] = d.eps;
        }
    }
    Ok(Linearization {
        value: DVector::from_vec(value),
        jacobian,
    })
}

/// `x ← x ⊕ δ`: additive outside the blocks, `q ← q ⊗ (1, δθ/2)` (not renormalised).
pub fn correct(x: &mut DVector<f64>, dx: &DVector<f64>, blocks: &[usize]) {
    let in_block = |i: usize| blocks.iter().any(|&o| (o..o + 4).contains(&i));
    for i in (0..x.len()).filter(|&i| !in_block(i)) {
        x[i] += dx[i];
    }
    for &o in blocks {
        let q = block(x.as_slice(), o);
        let d = [1.0, dx[o + 1] / 2.0, dx[o + 2] / 2.0, dx[o + 3] / 2.0];
        let r = qmul(q, d);
        for (k, v) in r.into_iter().enumerate() {
            x[o + k] = v;
        }
    }
}

/// `P ← G P Gᵀ`, `G = I − [δθ/2]×` on each block's tangent rows.
pub fn reset(p: &mut DMatrix<f64>, dx: &DVector<f64>, blocks: &[usize]) {
    let n = p.nrows();
    let mut g = DMatrix::<f64>::identity(n, n);
    for &o in blocks {
        let h = Vector3::new(dx[o + 1], dx[o + 2], dx[o + 3]) / 2.0;
        let block = Matrix3::identity() - h.cross_matrix();
        g.view_mut((o + 1, o + 1), (3, 3)).copy_from(&block);
    }
    *p = &g * &*p * g.transpose();
}
