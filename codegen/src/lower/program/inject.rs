//! An error-state quaternion's correction in a row (see [`crate::lower::error_state`]):
//! `δθ = u·(ν/s)` on the block's vector indices, `q ← q ⊗ (1, δθ/2)` (renormalised with
//! the row's other blocks), then the reset `P ← G P Gᵀ` — straight-line after the
//! unrolled rank-one correction, or after the shared loop while states are inhibited
//! (`δθ_j` zero for an inhibited `j`; the loop's own correction of `q` is overwritten).
//! A row's function resets P itself; in a vector update the reset is deferred to the end
//! (see [`super::deferred`]), so these return the `δθ/2` they applied.

use super::predict::{renormalize, store_state};
use super::row::{masked as row_masked, Accepted};
use super::scope::FnBuilder;
use crate::ir::{BinOp, Cond, Cost, LocalName, Operand, Rhs};
use crate::lower::{ErrorCorrection, Renormalize, RowFn};

/// Whether state index `a` is the `δθ` of one of the row's error-state blocks.
pub(super) fn is_theta(row: &RowFn, a: usize) -> bool {
    row.error_state
        .iter()
        .any(|c| a > c.offset && a < c.offset + 4)
}

/// `q ⊗ (1, h)`, `h = δθ/2`, from the current `q`, into `state`; returns `h`.
fn apply(
    fb: &mut FnBuilder<'_>,
    o: usize,
    theta: [Operand; 3],
    state: &mut [Option<Operand>],
) -> [Operand; 3] {
    let q: Vec<Operand> = (o..o + 4).map(|i| fb.state(i)).collect();
    let h: Vec<Operand> = (0..3)
        .map(|j| {
            let name = LocalName::Indexed2("half_dtheta", o, j);
            fb.binary(name, BinOp::Mul, theta[j], Operand::Const(0.5), Cost::Core)
        })
        .collect();
    // Each new component: q_i plus three signed products (q ⊗ (1, h)).
    let terms: [[(usize, usize, bool); 3]; 4] = [
        [(1, 0, false), (2, 1, false), (3, 2, false)],
        [(0, 0, true), (2, 2, true), (3, 1, false)],
        [(0, 1, true), (3, 0, true), (1, 2, false)],
        [(0, 2, true), (1, 1, true), (2, 0, false)],
    ];
    for (i, row) in terms.iter().enumerate() {
        let mut acc = q[i];
        for (t, &(m, j, plus)) in row.iter().enumerate() {
            let name = LocalName::Indexed2("qh", o + i, t);
            let p = fb.binary(name, BinOp::Mul, q[m], h[j], Cost::Core);
            let op = if plus { BinOp::Add } else { BinOp::Sub };
            let name = LocalName::Indexed2("qdq", o + i, t);
            acc = fb.binary(name, op, acc, p, Cost::Core);
        }
        state[o + i] = Some(acc);
    }
    [h[0], h[1], h[2]]
}

/// The reset step of one block with `δθ/2` bound (halving is exact in binary floating
/// point, so a sum of halves is the half of the sum, bit for bit).
fn reset(fb: &mut FnBuilder<'_>, c: &ErrorCorrection, half: [Operand; 3]) {
    for (&s, &v) in c.half_theta.iter().zip(&half) {
        fb.bind(s, v);
    }
    let mut none = vec![None; fb.lf.spec.state_len()];
    fb.step(&c.reset, &mut none);
}

/// `P ← G P Gᵀ` for every block of `corrections`, with its `δθ/2` of `halves` (same order).
pub(super) fn reset_all(
    fb: &mut FnBuilder<'_>,
    corrections: &[ErrorCorrection],
    halves: &[[Operand; 3]],
) {
    for (c, &half) in corrections.iter().zip(halves) {
        reset(fb, c, half);
    }
}

/// After the unrolled correction (`dx`: each corrected state's `u·(ν/s)`): every block's
/// `δθ` applied into `state`; the `δθ/2`, one per block of the row (the caller resets P).
pub(super) fn unrolled(
    fb: &mut FnBuilder<'_>,
    row: &RowFn,
    dx: &[Option<Operand>],
    state: &mut [Option<Operand>],
) -> Vec<[Operand; 3]> {
    let mut halves = Vec::new();
    for c in &row.error_state {
        let theta = [0, 1, 2].map(|j| dx[c.offset + 1 + j].unwrap_or(Operand::Const(0.0)));
        halves.push(apply(fb, c.offset, theta, state));
    }
    halves
}

/// The shared correction, then every block's `δθ` (inhibited elements zero) applied to
/// `q` as it was before it, renormalised and stored; the `δθ/2`, one per block of the row
/// (the caller resets P).
pub(super) fn masked(
    fb: &mut FnBuilder<'_>,
    row: &RowFn,
    u: &[Operand],
    acc: &Accepted,
) -> Vec<[Operand; 3]> {
    let mut thetas = Vec::new();
    let mut state = vec![None; fb.lf.spec.state_len()];
    for c in &row.error_state {
        for (i, slot) in state.iter_mut().enumerate().skip(c.offset).take(4) {
            *slot = Some(fb.state(i));
        }
        let theta = [0, 1, 2].map(|j| {
            let a = c.offset + 1 + j;
            let ua = row
                .u
                .iter()
                .position(|&(b, _)| b == a)
                .map_or(Operand::Const(0.0), |k| u[k]);
            let d = fb.binary(
                LocalName::Indexed("dx", a),
                BinOp::Mul,
                ua,
                acc.nu_over_s,
                Cost::Core,
            );
            let rhs = Rhs::Select(Cond::Inhibited(a), Operand::Const(0.0), d);
            fb.let_(LocalName::Indexed("dtheta", a), rhs, Cost::Core)
        });
        thetas.push(theta);
    }
    let stmt = row_masked(fb.lf, row, u, acc);
    fb.push(stmt);
    let mut blocks = Vec::new();
    let mut halves = Vec::new();
    for (c, &theta) in row.error_state.iter().zip(&thetas) {
        halves.push(apply(fb, c.offset, theta, &mut state));
        blocks.push(Renormalize {
            offset: c.offset,
            len: 4,
        });
    }
    renormalize(fb, &blocks, &mut state);
    store_state(fb, &state);
    halves
}
