//! Error-state (multiplicative) quaternions, `error_state = true;` in a `quat` block.
//!
//! Convention (MODEL.md's, where `omega(w) q = q ⊗ (0, w)` and `C(q)` takes NED into body
//! axes): the true attitude is `q ⊗ δq` with `δq = exp(δθ/2) ≈ (1, δθ/2)`, `δθ` the
//! rotation error in body axes. The covariance holds `δθ` at the indices of the
//! quaternion's vector part (`q_1..q_3` ↦ `δθ_x..δθ_z`); the index of `q_0` has no
//! covariance. The Jacobians on the tangent space, derived here on the DAG:
//! - a column of `q`, in any row of F or H, becomes three `δθ` columns by the chain rule
//!   `∂/∂δθ_l = Σ_m ∂/∂q_m · E_ml(q)`, `E(q)·e_l = ½ q ⊗ (0, e_l)`;
//! - the rows of `δθ` in F: the checker guarantees `q⁺ = q ⊗ p` with `p` independent of `q`
//!   (`p = ∂q⁺/∂q_0`), so `δθ⁺ = 2 vec(conj(p) ⊗ δq ⊗ p)/|p|²` to first order:
//!   `∂δθ⁺/∂δθ_l = vec(conj(p) ⊗ (0, e_l) ⊗ p)/|p|²` and, for another state `x_k`,
//!   `∂δθ⁺/∂x_k = 2 vec(conj(p) ⊗ ∂p/∂x_k)/|p|²` (exact derivatives of the Euler step,
//!   nothing assumed of `|q|`).
//!
//! A row's correction `δθ = K ν` is applied as `q ← q ⊗ (1, δθ/2)`, renormalised (the
//! exponential map to first order: the rotation angle is `2·atan(|δθ|/2)`, `|δθ|` less
//! `|δθ|³/12`), then the covariance is reset, `P ← G P Gᵀ` with the first-order reset
//! Jacobian `G = I − [δθ/2]×` on the `δθ` block ([`reset_step`]) — after each row in a
//! row's own function, once after the last row in a vector update (by the sum of the rows'
//! `δθ`: `crate::lower::program`'s `deferred`).

use crate::elaborate::SparseRow;
use crate::lower::{LoweredFilter, Step, Target};
use crate::sym::{cse, ExprId, Graph, SymbolId};

/// `a ⊗ b`, scalar first.
fn qmul(g: &mut Graph, a: [ExprId; 4], b: [ExprId; 4]) -> [ExprId; 4] {
    let p = |g: &mut Graph, i: usize, j: usize| g.mul(a[i], b[j]);
    let t = |g: &mut Graph, terms: [(usize, usize, f64); 4]| {
        let parts: Vec<(ExprId, f64)> = terms.iter().map(|&(i, j, c)| (p(g, i, j), c)).collect();
        g.linear(0.0, &parts)
    };
    [
        t(g, [(0, 0, 1.0), (1, 1, -1.0), (2, 2, -1.0), (3, 3, -1.0)]),
        t(g, [(0, 1, 1.0), (1, 0, 1.0), (2, 3, 1.0), (3, 2, -1.0)]),
        t(g, [(0, 2, 1.0), (2, 0, 1.0), (3, 1, 1.0), (1, 3, -1.0)]),
        t(g, [(0, 3, 1.0), (3, 0, 1.0), (1, 2, 1.0), (2, 1, -1.0)]),
    ]
}

fn conj(g: &mut Graph, a: [ExprId; 4]) -> [ExprId; 4] {
    [a[0], g.neg(a[1]), g.neg(a[2]), g.neg(a[3])]
}

/// The offsets of the error-state quaternion blocks.
pub(crate) fn blocks(lf_spec: &estimator_spec::model::Estimator) -> Vec<usize> {
    lf_spec
        .states
        .iter()
        .filter(|s| s.error_state)
        .map(|s| s.offset)
        .collect()
}

fn quaternion(states: &[ExprId], o: usize) -> [ExprId; 4] {
    [states[o], states[o + 1], states[o + 2], states[o + 3]]
}

/// `E(q)`: column `l` is `½ q ⊗ (0, e_l)`.
fn tangent_map(g: &mut Graph, q: [ExprId; 4]) -> [[ExprId; 4]; 3] {
    let half = g.constant(0.5);
    let mut cols = [[half; 4]; 3];
    for (l, col) in cols.iter_mut().enumerate() {
        let mut e = [g.zero(); 4];
        e[l + 1] = half;
        *col = qmul(g, q, e);
    }
    cols
}

/// A row over the state's columns with every error-state block's `q` columns replaced by
/// its `δθ` columns (chain rule through `E(q)`); `skip`: a block whose columns this row
/// already has in `δθ` form.
fn to_tangent(
    g: &mut Graph,
    states: &[ExprId],
    row: &SparseRow,
    blocks: &[usize],
    skip: Option<usize>,
) -> SparseRow {
    let mut out: Vec<(usize, ExprId)> = Vec::new();
    let in_block = |k: usize| {
        blocks
            .iter()
            .copied()
            .find(|&o| Some(o) != skip && (o..o + 4).contains(&k))
    };
    out.extend(row.iter().copied().filter(|&(k, _)| in_block(k).is_none()));
    for &o in blocks.iter().filter(|&&o| Some(o) != skip) {
        let d: Vec<(usize, ExprId)> = row
            .iter()
            .copied()
            .filter(|&(k, _)| (o..o + 4).contains(&k))
            .collect();
        if d.is_empty() {
            continue;
        }
        let e = tangent_map(g, quaternion(states, o));
        for (l, col) in e.iter().enumerate() {
            let terms: Vec<ExprId> = d.iter().map(|&(k, dk)| g.mul(dk, col[k - o])).collect();
            let v = g.sum(&terms);
            if !g.is_zero(v) {
                out.push((o + 1 + l, v));
            }
        }
    }
    out.sort_by_key(|&(k, _)| k);
    out
}

/// H on the tangent space: every row's quaternion columns through `E(q)`.
pub(crate) fn measurement_rows(
    g: &mut Graph,
    states: &[ExprId],
    rows: &[SparseRow],
    blocks: &[usize],
) -> Vec<SparseRow> {
    rows.iter()
        .map(|r| to_tangent(g, states, r, blocks, None))
        .collect()
}

/// F on the tangent space (rows and columns by covariance index; the row of `q_0` the
/// unit row, its index having no covariance).
pub(crate) fn process_rows(
    g: &mut Graph,
    states: &[ExprId],
    next_state: &[ExprId],
    ids: &[SymbolId],
    rows: &[SparseRow],
    blocks: &[usize],
) -> Vec<SparseRow> {
    let mut out: Vec<SparseRow> = rows
        .iter()
        .map(|r| to_tangent(g, states, r, blocks, None))
        .collect();
    for &o in blocks {
        let p: Vec<ExprId> = (0..4).map(|i| g.diff(next_state[o + i], ids[o])).collect();
        let p = [p[0], p[1], p[2], p[3]];
        let squares: Vec<ExprId> = p.iter().map(|&x| g.powi(x, 2)).collect();
        let norm2 = g.sum(&squares);
        let one = g.one();
        let inv = g.div(one, norm2);
        let pc = conj(g, p);
        // The δθ rows over the other states (through p), then in δθ form for other blocks.
        let mut theta: Vec<SparseRow> = vec![Vec::new(); 3];
        let others: Vec<usize> = (0..states.len())
            .filter(|k| !(o..o + 4).contains(k))
            .collect();
        for &k in &others {
            let dp: Vec<ExprId> = p.iter().map(|&x| g.diff(x, ids[k])).collect();
            if dp.iter().all(|&x| g.is_zero(x)) {
                continue;
            }
            let prod = qmul(g, pc, [dp[0], dp[1], dp[2], dp[3]]);
            for (j, row) in theta.iter_mut().enumerate() {
                let two_inv = g.scale(inv, 2.0);
                let v = g.mul(prod[j + 1], two_inv);
                if !g.is_zero(v) {
                    row.push((k, v));
                }
            }
        }
        for l in 0..3 {
            let mut e = [g.zero(); 4];
            e[l + 1] = one;
            let left = qmul(g, pc, e);
            let rot = qmul(g, left, p);
            for (j, row) in theta.iter_mut().enumerate() {
                let v = g.mul(rot[j + 1], inv);
                if !g.is_zero(v) {
                    row.push((o + 1 + l, v));
                }
            }
        }
        for (j, row) in theta.into_iter().enumerate() {
            let mut row = to_tangent(g, states, &row, blocks, Some(o));
            row.sort_by_key(|&(k, _)| k);
            out[o + 1 + j] = row;
        }
        out[o] = vec![(o, one)];
    }
    out
}

/// The structure of the reset: for each covariance index, the indices its new row reads
/// (the `δθ` block for its rows, itself otherwise).
pub(crate) fn reset_support(n: usize, blocks: &[usize]) -> Vec<Vec<usize>> {
    let mut rows: Vec<Vec<usize>> = (0..n).map(|i| vec![i]).collect();
    for &o in blocks {
        for row in rows.iter_mut().skip(o + 1).take(3) {
            *row = (o + 1..o + 4).collect();
        }
    }
    rows
}

/// The symbols a row's correction of block `o` binds for the reset: `δθ/2` (x, y, z).
pub(crate) fn half_theta_symbols(g: &mut Graph, o: usize) -> [ExprId; 3] {
    [0, 1, 2].map(|j| g.symbol(&format!("half_dtheta{o}_{j}")))
}

/// `P ← G P Gᵀ`, `G = I − [h]×` with `h = δθ/2` on block `o`'s `δθ` rows: every stored
/// entry in those rows, read as the correction left it.
pub(crate) fn reset_step(lf: &mut LoweredFilter, o: usize, h: [ExprId; 3]) -> Step {
    let g = &mut lf.model.graph;
    let one = g.one();
    // G = I − [h]×: [[1, h2, −h1], [−h2, 1, h0], [h1, −h0, 1]].
    let nh: Vec<ExprId> = h.iter().map(|&x| g.neg(x)).collect();
    let gm = [[one, h[2], nh[1]], [nh[2], one, h[0]], [h[1], nh[0], one]];
    let rows = o + 1..o + 4;
    let entries = lf.covariance.entries.clone();
    let mut roots = Vec::new();
    let mut targets = Vec::new();
    for (slot, &(i, j)) in entries.iter().enumerate() {
        let (ri, rj) = (rows.contains(&i), rows.contains(&j));
        if !ri && !rj {
            continue;
        }
        let side = |x: usize| -> Vec<(usize, ExprId)> {
            if rows.contains(&x) {
                (0..3).map(|m| (o + 1 + m, gm[x - o - 1][m])).collect()
            } else {
                vec![(x, one)]
            }
        };
        let (a, b) = (side(i), side(j));
        let mut terms = Vec::new();
        for &(k, gk) in &a {
            for &(l, gl) in &b {
                let p = lf.cov(k, l);
                let t = lf.model.graph.product(&[gk, p, gl]);
                terms.push(t);
            }
        }
        roots.push(lf.model.graph.sum(&terms));
        targets.push(Target::Cov(slot));
    }
    Step {
        label: "reset: P = G P Gᵀ, G = I − [δθ/2]× (δθ rows)",
        program: cse(&lf.model.graph, &roots),
        targets,
        load_cov: true,
    }
}
