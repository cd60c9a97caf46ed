//! `P ← A P Aᵀ` for a symmetric 4×4 block in the quaternion basis of symmetric matrices.
//!
//! With `L(x)`, `R(y)` the matrices of `v ↦ x ⊗ v` and `v ↦ v ⊗ y`, the ten matrices
//! `E₀ = I` and `E_ij = L(eᵢ) R(eⱼ)` (i, j = 1..3) are symmetric signed permutations, and
//! orthogonal: every symmetric 4×4 matrix is `Σ_X c_X E_X`, `c_X = ⟨P, E_X⟩ / 4`. When A is
//! a quaternion product (`I + Te/2 Ω(w)` is `R(1, Te/2 w)`), `A E_X Aᵀ` mixes few basis
//! matrices: `R(a) E_ij R(a)ᵀ = Σ_m N_mj E_im`, N the rotation of `a` scaled by `|a|²`, and
//! `A E₀ Aᵀ = |a|² E₀`. So the block is taken to the basis (additions only), its 10
//! coefficients mixed by `T_YX = ⟨A E_X Aᵀ, E_Y⟩ / 4` (27 products instead of the 48 of
//! `A P`), and taken back (additions only).
//!
//! Nothing here assumes a convention: T is derived symbolically from A's entries, so any
//! A gives the exact `A P Aᵀ`; the lowering keeps this form only where it is cheaper.

use std::collections::BTreeMap;

use super::{LoweredFilter, Target};
use crate::sym::{ExprId, Node};

/// A step's outputs: `(label, roots, targets)`.
pub(super) type StepParts = (&'static str, Vec<ExprId>, Vec<Target>);

type Mat4 = [[f64; 4]; 4];

/// Hamilton product, scalar first.
fn quat_mul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

fn unit(k: usize) -> [f64; 4] {
    let mut e = [0.0; 4];
    e[k] = 1.0;
    e
}

/// The ten basis matrices: `E₀ = I`, then `E_ij = (v ↦ eᵢ ⊗ v ⊗ eⱼ)` row-major in (i, j).
pub(super) fn basis() -> Vec<Mat4> {
    let mut out = vec![{
        let mut m = [[0.0; 4]; 4];
        for (k, row) in m.iter_mut().enumerate() {
            row[k] = 1.0;
        }
        m
    }];
    for i in 1..4 {
        for j in 1..4 {
            let mut m = [[0.0; 4]; 4];
            for b in 0..4 {
                let col = quat_mul(quat_mul(unit(i), unit(b)), unit(j));
                for (a, v) in col.iter().enumerate() {
                    m[a][b] = *v;
                }
            }
            out.push(m);
        }
    }
    out
}

fn is_diagonal(m: &Mat4) -> bool {
    (0..4).all(|a| (0..4).all(|b| a == b || m[a][b] == 0.0))
}

/// The two positions `(a, b)`, `a < b`, of an off-diagonal basis matrix, with its signs.
fn off_positions(m: &Mat4) -> Vec<((usize, usize), f64)> {
    let mut out = Vec::new();
    for a in 0..4 {
        for b in a + 1..4 {
            if m[a][b] != 0.0 {
                out.push(((a, b), m[a][b]));
            }
        }
    }
    out
}

/// Locals for the two-level sums `Σ_a signs[r][a] · values[a]` (one row per output):
/// level one `values[0] ± values[1]`, `values[2] ± values[3]` as locals, each output one
/// addition of two of them. Returns the level-one step and the outputs.
fn butterfly(
    lf: &mut LoweredFilter,
    tag: &str,
    values: [ExprId; 4],
    signs: &[[f64; 4]],
) -> (StepParts, Vec<ExprId>) {
    let mut level_one: BTreeMap<(usize, bool), ExprId> = BTreeMap::new();
    let mut roots = Vec::new();
    let mut targets = Vec::new();
    let mut outputs = Vec::with_capacity(signs.len());
    for s in signs {
        let mut terms = Vec::with_capacity(2);
        for pair in [0, 2] {
            let same = s[pair] == s[pair + 1];
            let local = *level_one.entry((pair, same)).or_insert_with(|| {
                let e = if same {
                    lf.model.graph.add(values[pair], values[pair + 1])
                } else {
                    lf.model.graph.sub(values[pair], values[pair + 1])
                };
                let sym = lf
                    .model
                    .graph
                    .symbol(&format!("{tag}{pair}{}", if same { "p" } else { "m" }));
                roots.push(e);
                targets.push(Target::Local(
                    lf.model.graph.symbol_id(sym).expect("a fresh symbol"),
                ));
                sym
            });
            terms.push((local, s[pair]));
        }
        outputs.push(lf.model.graph.linear(0.0, &terms));
    }
    (
        ("quaternion block: butterfly sums", roots, targets),
        outputs,
    )
}

fn local(lf: &mut LoweredFilter, name: &str) -> (ExprId, Target) {
    let sym = lf.model.graph.symbol(name);
    let id = lf.model.graph.symbol_id(sym).expect("a fresh symbol");
    (sym, Target::Local(id))
}

/// The steps computing `P_RR ← A P_RR Aᵀ` for the four `rows` through the basis (they
/// read `P_RR` as it is when they start, and write it). `a[r][c]` is A's entry for rows
/// `rows[r]`, `rows[c]`.
pub(super) fn conjugate(
    lf: &mut LoweredFilter,
    tag: &str,
    rows: &[usize],
    a: &[[ExprId; 4]; 4],
) -> Option<Vec<StepParts>> {
    if rows.len() != 4 {
        return None;
    }
    let basis = basis();
    let cov = |lf: &mut LoweredFilter, x: usize, y: usize| lf.cov(rows[x], rows[y]);
    let diag_types: Vec<usize> = (0..basis.len())
        .filter(|&x| is_diagonal(&basis[x]))
        .collect();
    let off_types: Vec<usize> = (0..basis.len())
        .filter(|&x| !is_diagonal(&basis[x]))
        .collect();
    if diag_types.len() != 4
        || off_types
            .iter()
            .any(|&x| off_positions(&basis[x]).len() != 2)
    {
        return None;
    }
    let mut steps = Vec::new();

    // T_YX = ⟨A E_X Aᵀ, E_Y⟩ / 4, exact polynomials in A's entries.
    let mut t = vec![vec![None; basis.len()]; basis.len()];
    for (x, ex) in basis.iter().enumerate() {
        // M = A E_X Aᵀ: M_ab = Σ_cd A_ac E_cd A_bd.
        let mut m = [[lf.model.graph.zero(); 4]; 4];
        for (ia, row) in m.iter_mut().enumerate() {
            for (ib, entry) in row.iter_mut().enumerate() {
                let mut terms = Vec::new();
                for c in 0..4 {
                    for d in 0..4 {
                        if ex[c][d] != 0.0 {
                            let p = lf.model.graph.mul(a[ia][c], a[ib][d]);
                            terms.push((p, ex[c][d]));
                        }
                    }
                }
                *entry = lf.model.graph.linear(0.0, &terms);
            }
        }
        for (y, ey) in basis.iter().enumerate() {
            let mut terms = Vec::new();
            for ia in 0..4 {
                for ib in 0..4 {
                    if ey[ia][ib] != 0.0 {
                        terms.push((m[ia][ib], ey[ia][ib] / 4.0));
                    }
                }
            }
            let e = lf.model.graph.linear(0.0, &terms);
            if !lf.model.graph.is_zero(e) {
                t[y][x] = Some(e);
            }
        }
    }
    let mixing: usize = t.iter().flatten().filter(|e| e.is_some()).count();
    // Beyond this the products of the mixing cost more than `A P Aᵀ` directly.
    if mixing > 28 {
        return None;
    }

    // Forward. Diagonal types: `c_X = ¼ Σ σ_a P_aa`; off-diagonal ones: `c_X = ½ (σ P_ab +
    // σ' P_cd)`. The values x_X below are `2 c_X` (`4 c_X` for E₀, the identity), so
    // T's columns take a factor ½ (¼ for E₀).
    let diag_values = [0, 1, 2, 3].map(|k| cov(lf, k, k));
    let signs: Vec<[f64; 4]> = diag_types
        .iter()
        .map(|&x| [0, 1, 2, 3].map(|k| basis[x][k][k]))
        .collect();
    let (level_one, sums) = butterfly(lf, &format!("QB{tag}_d"), diag_values, &signs);
    steps.push(level_one);
    let mut x_value: BTreeMap<usize, ExprId> = BTreeMap::new();
    let mut column_scale: BTreeMap<usize, f64> = BTreeMap::new();
    for (&x, &sum) in diag_types.iter().zip(&sums) {
        if x == 0 {
            x_value.insert(x, sum);
            column_scale.insert(x, 0.25);
        } else {
            // `c_X = (½σ)·x_X` with `x_X = ½σ Σ`, σ chosen so x_X is not a negated sum.
            let s = &basis[x];
            let sign = if s[0][0] < 0.0 && s[2][2] < 0.0 {
                -0.5
            } else {
                0.5
            };
            x_value.insert(x, lf.model.graph.scale(sum, sign));
            column_scale.insert(x, sign);
        }
    }
    let mut pair_local: BTreeMap<((usize, usize), (usize, usize), bool), ExprId> = BTreeMap::new();
    let mut roots = Vec::new();
    let mut targets = Vec::new();
    for &x in &off_types {
        let pos = off_positions(&basis[x]);
        let ((p0, s0), (p1, s1)) = (pos[0], pos[1]);
        let same = s0 == s1;
        let key = (p0, p1, same);
        let pair = match pair_local.get(&key) {
            Some(&l) => l,
            None => {
                let (v0, v1) = (cov(lf, p0.0, p0.1), cov(lf, p1.0, p1.1));
                let e = if same {
                    lf.model.graph.add(v0, v1)
                } else {
                    lf.model.graph.sub(v0, v1)
                };
                let name = format!(
                    "QB{tag}_{}{}{}{}{}",
                    p0.0,
                    p0.1,
                    p1.0,
                    p1.1,
                    if same { "p" } else { "m" }
                );
                let (sym, target) = local(lf, &name);
                roots.push(e);
                targets.push(target);
                pair_local.insert(key, sym);
                sym
            }
        };
        x_value.insert(x, lf.model.graph.scale(pair, s0));
        column_scale.insert(x, 0.5);
    }
    steps.push(("quaternion block: pair sums", roots, targets));

    // Mixing: C'_Y = Σ_X (T_YX · scale_X) x_X, the coefficients `T_YX · scale_X` that
    // are affine in the same squares sharing one local (see [`shared_affine_part`]).
    let mut coefs: Vec<Vec<(usize, ExprId)>> = Vec::with_capacity(basis.len());
    for row in &t {
        let mut r = Vec::new();
        for (x, entry) in row.iter().enumerate() {
            if let Some(txy) = *entry {
                r.push((x, lf.model.graph.scale(txy, column_scale[&x])));
            }
        }
        coefs.push(r);
    }
    if let Some((step, rewrite)) = shared_affine_part(lf, tag, &coefs) {
        steps.push(step);
        for row in &mut coefs {
            for (_, c) in row.iter_mut() {
                if let Some(&r) = rewrite.get(c) {
                    *c = r;
                }
            }
        }
    }
    let mut mixed: Vec<ExprId> = Vec::with_capacity(basis.len());
    for row in &coefs {
        let terms: Vec<(ExprId, f64)> = row
            .iter()
            .map(|&(x, c)| {
                // A negated sum as a factor would cost a negation: its sign goes outside.
                let negated = match lf.model.graph.node(c) {
                    Node::Add { constant, terms } => {
                        constant.get() <= 0.0 && terms.iter().all(|&(_, k)| k.get() < 0.0)
                    }
                    _ => false,
                };
                if negated {
                    let c = lf.model.graph.neg(c);
                    (lf.model.graph.mul(c, x_value[&x]), -1.0)
                } else {
                    (lf.model.graph.mul(c, x_value[&x]), 1.0)
                }
            })
            .collect();
        mixed.push(lf.model.graph.linear(0.0, &terms));
    }
    // Each off-diagonal coefficient may be held negated, so that no new entry is a
    // negated sum: the cheapest choice of the 2⁶, by op count.
    let coef_syms: Vec<ExprId> = (0..basis.len())
        .map(|y| lf.model.graph.symbol(&format!("QB{tag}_c{y}")))
        .collect();
    let off_entry = |lf: &mut LoweredFilter, flip: &[f64], ia: usize, ib: usize| {
        let terms: Vec<(ExprId, f64)> = off_types
            .iter()
            .filter(|&&y| basis[y][ia][ib] != 0.0)
            .map(|&y| (coef_syms[y], basis[y][ia][ib] * flip[y]))
            .collect();
        lf.model.graph.linear(0.0, &terms)
    };
    let mut best: Option<(usize, Vec<f64>)> = None;
    for mask in 0..1usize << off_types.len() {
        let mut flip = vec![1.0; basis.len()];
        for (bit, &y) in off_types.iter().enumerate() {
            if mask >> bit & 1 == 1 {
                flip[y] = -1.0;
            }
        }
        let mut roots: Vec<ExprId> = off_types
            .iter()
            .map(|&y| lf.model.graph.scale(mixed[y], flip[y]))
            .collect();
        for ia in 0..4 {
            for ib in ia + 1..4 {
                roots.push(off_entry(lf, &flip, ia, ib));
            }
        }
        let cost = crate::sym::cse(&lf.model.graph, &roots).op_count().total();
        if best.as_ref().map_or(true, |(c, _)| cost < *c) {
            best = Some((cost, flip));
        }
    }
    let flip = best
        .map(|(_, f)| f)
        .unwrap_or_else(|| vec![1.0; basis.len()]);
    let mut roots = Vec::new();
    let mut targets = Vec::new();
    for (y, &e) in mixed.iter().enumerate() {
        roots.push(lf.model.graph.scale(e, flip[y]));
        targets.push(Target::Local(
            lf.model
                .graph
                .symbol_id(coef_syms[y])
                .expect("a fresh symbol"),
        ));
    }
    let new_coef = coef_syms.clone();
    steps.push(("quaternion block: coefficients mixed by A", roots, targets));

    // Back: P_ab = Σ_Y C'_Y E_Y[a][b].
    let diag_coefs = [0, 1, 2, 3].map(|k| new_coef[diag_types[k]]);
    let signs: Vec<[f64; 4]> = (0..4)
        .map(|k| [0, 1, 2, 3].map(|y| basis[diag_types[y]][k][k]))
        .collect();
    let (level_one, diag_new) = butterfly(lf, &format!("QB{tag}_b"), diag_coefs, &signs);
    steps.push(level_one);
    let mut roots = Vec::new();
    let mut targets = Vec::new();
    for (k, &e) in diag_new.iter().enumerate() {
        roots.push(e);
        targets.push(Target::Cov(lf.covariance.slot(rows[k], rows[k])?));
    }
    for ia in 0..4 {
        for ib in ia + 1..4 {
            roots.push(off_entry(lf, &flip, ia, ib));
            targets.push(Target::Cov(lf.covariance.slot(rows[ia], rows[ib])?));
        }
    }
    steps.push(("quaternion block: P_RR back from the basis", roots, targets));
    Some(steps)
}

/// A polynomial `c + Σ kᵢ mᵢ` over squares `mᵢ = sᵢ²` of symbols, as `(c, [(mᵢ, kᵢ)])`.
fn affine_in_squares(lf: &LoweredFilter, e: ExprId) -> Option<(f64, Vec<(ExprId, f64)>)> {
    let Node::Add { constant, terms } = lf.model.graph.node(e) else {
        return None;
    };
    let is_square = |m: ExprId| match lf.model.graph.node(m) {
        Node::Mul { coef, factors } => {
            coef.get() == 1.0
                && matches!(factors.as_slice(), [(s, 2)] if matches!(lf.model.graph.node(*s), Node::Symbol(_)))
        }
        _ => false,
    };
    terms.iter().all(|&(m, _)| is_square(m)).then(|| {
        (
            constant.get(),
            terms.iter().map(|&(m, k)| (m, k.get())).collect(),
        )
    })
}

/// Coefficients affine in the same squares (`½ + ½p² − ½q² − ½r²`, the diagonal of a
/// scaled rotation matrix, and `¼ + ¼(p² + q² + r²)`, its `|a|²/4`) rewritten on one
/// shared local `κ = ½ − ½ Σ mᵢ`: each becomes `α + β κ + e mⱼ` (one or two operations
/// instead of four). Returns the step computing the squares and κ, and the rewrites;
/// `None` when fewer than two coefficients take the form.
fn shared_affine_part(
    lf: &mut LoweredFilter,
    tag: &str,
    coefs: &[Vec<(usize, ExprId)>],
) -> Option<(StepParts, BTreeMap<ExprId, ExprId>)> {
    let mut polys: BTreeMap<ExprId, (f64, Vec<(ExprId, f64)>)> = BTreeMap::new();
    for &(_, c) in coefs.iter().flatten() {
        if let Some(p) = affine_in_squares(lf, c) {
            polys.insert(c, p);
        }
    }
    let mut squares: Vec<ExprId> = polys
        .values()
        .flat_map(|(_, t)| t.iter().map(|&(m, _)| m))
        .collect();
    squares.sort_unstable();
    squares.dedup();
    // `(α, β, extra)` with `c + Σ kᵢ mᵢ = α + β (½ − ½ Σ mᵢ) + extra`, extra one term or
    // none: the k's other than extra's are all equal, to −β/2.
    let mut forms: BTreeMap<ExprId, (f64, f64, Option<(ExprId, f64)>)> = BTreeMap::new();
    for (&e, (c, terms)) in &polys {
        let k_of = |m: ExprId| {
            terms
                .iter()
                .find(|&&(t, _)| t == m)
                .map_or(0.0, |&(_, k)| k)
        };
        let candidates = std::iter::once(None).chain(squares.iter().map(|&m| Some(m)));
        for extra in candidates {
            let rest: Vec<f64> = squares
                .iter()
                .filter(|&&m| Some(m) != extra)
                .map(|&m| k_of(m))
                .collect();
            let Some(&k) = rest.first() else { continue };
            if rest.iter().any(|&r| r != k) || k == 0.0 {
                continue;
            }
            let beta = -2.0 * k;
            let alpha = c - beta * 0.5;
            let extra = extra.map(|m| (m, k_of(m) - k)).filter(|&(_, e)| e != 0.0);
            forms.insert(e, (alpha, beta, extra));
            break;
        }
    }
    if forms.len() < 2 {
        return None;
    }
    let mut roots = Vec::new();
    let mut targets = Vec::new();
    let mut square_local: BTreeMap<ExprId, ExprId> = BTreeMap::new();
    for (n, &m) in squares.iter().enumerate() {
        let (sym, target) = local(lf, &format!("QB{tag}_sq{n}"));
        roots.push(m);
        targets.push(target);
        square_local.insert(m, sym);
    }
    let kappa_terms: Vec<(ExprId, f64)> = squares.iter().map(|&m| (m, -0.5)).collect();
    let kappa = lf.model.graph.linear(0.5, &kappa_terms);
    let (kappa_sym, target) = local(lf, &format!("QB{tag}_kappa"));
    roots.push(kappa);
    targets.push(target);
    let mut rewrite = BTreeMap::new();
    for (e, (alpha, beta, extra)) in forms {
        let mut terms = vec![(kappa_sym, beta)];
        if let Some((m, k)) = extra {
            terms.push((square_local[&m], k));
        }
        rewrite.insert(e, lf.model.graph.linear(alpha, &terms));
    }
    Some((
        (
            "quaternion block: the shared part of A's rotation",
            roots,
            targets,
        ),
        rewrite,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_basis_is_symmetric_orthogonal_signed_permutations() {
        let b = basis();
        for (x, m) in b.iter().enumerate() {
            for r in 0..4 {
                assert_eq!(
                    (0..4).filter(|&c| m[r][c] != 0.0).count(),
                    1,
                    "E{x} row {r}"
                );
                for c in 0..4 {
                    assert_eq!(m[r][c], m[c][r], "E{x} symmetric");
                }
            }
            for (y, n) in b.iter().enumerate() {
                let dot: f64 = (0..4)
                    .flat_map(|r| (0..4).map(move |c| (r, c)))
                    .map(|(r, c)| m[r][c] * n[r][c])
                    .sum();
                assert_eq!(dot, if x == y { 4.0 } else { 0.0 }, "⟨E{x}, E{y}⟩");
            }
        }
    }
}
