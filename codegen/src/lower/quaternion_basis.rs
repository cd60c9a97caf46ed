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
use crate::sym::{cse, ExprId, Node};

/// A step's outputs: `(label, roots, targets)`.
pub(super) type StepParts = (&'static str, Vec<ExprId>, Vec<Target>);

type Mat4 = [[f64; 4]; 4];

/// Two positions of P and whether they are added (`true`) or subtracted.
type PairKey = ((usize, usize), (usize, usize), bool);

/// Mixings with more non-zero entries cost more than `A P Aᵀ` directly.
const MAX_MIXING_ENTRIES: usize = 28;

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
    let matrix = |f: &dyn Fn([f64; 4]) -> [f64; 4]| {
        let mut m = [[0.0; 4]; 4];
        for b in 0..4 {
            for (row, v) in m.iter_mut().zip(f(unit(b))) {
                row[b] = v;
            }
        }
        m
    };
    let mut out = vec![matrix(&|v| v)];
    for i in 1..4 {
        for j in 1..4 {
            out.push(matrix(&|v| quat_mul(quat_mul(unit(i), v), unit(j))));
        }
    }
    out
}

/// The non-zero entries `((a, b), sign)` of a basis matrix, `a ≤ b`.
fn upper_entries(m: &Mat4) -> Vec<((usize, usize), f64)> {
    (0..4)
        .flat_map(|a| (a..4).map(move |b| (a, b)))
        .filter(|&(a, b)| m[a][b] != 0.0)
        .map(|(a, b)| ((a, b), m[a][b]))
        .collect()
}

fn is_diagonal(m: &Mat4) -> bool {
    upper_entries(m).iter().all(|&((a, b), _)| a == b)
}

/// One step under construction whose outputs are all fresh locals.
struct Locals {
    label: &'static str,
    roots: Vec<ExprId>,
    targets: Vec<Target>,
}

impl Locals {
    fn new(label: &'static str) -> Self {
        Self {
            label,
            roots: Vec::new(),
            targets: Vec::new(),
        }
    }

    /// A fresh local `name` holding `value`.
    fn bind(&mut self, lf: &mut LoweredFilter, name: &str, value: ExprId) -> ExprId {
        let sym = lf.model.graph.symbol(name);
        let id = lf.model.graph.symbol_id(sym).expect("a fresh symbol");
        self.roots.push(value);
        self.targets.push(Target::Local(id));
        sym
    }

    fn done(self) -> StepParts {
        (self.label, self.roots, self.targets)
    }
}

/// `x + s·y` for `s = ±1`.
fn plus_or_minus(lf: &mut LoweredFilter, x: ExprId, s: f64, y: ExprId) -> ExprId {
    lf.model.graph.linear(0.0, &[(x, 1.0), (y, s)])
}

/// The sums `Σ_a signs[r][a] · values[a]`, one per row of `signs`, in two levels: the
/// locals `values[0] ± values[1]` and `values[2] ± values[3]` (a step of their own, so
/// that they are not flattened away), then one addition of two of them per row.
fn butterfly(
    lf: &mut LoweredFilter,
    name: &str,
    values: [ExprId; 4],
    signs: &[[f64; 4]],
) -> (StepParts, Vec<ExprId>) {
    let mut step = Locals::new("quaternion block: butterfly sums");
    let mut level_one: BTreeMap<(usize, bool), ExprId> = BTreeMap::new();
    let mut outputs = Vec::with_capacity(signs.len());
    for s in signs {
        let mut terms = Vec::with_capacity(2);
        for pair in [0, 2] {
            let same = s[pair] == s[pair + 1];
            let local = match level_one.get(&(pair, same)) {
                Some(&l) => l,
                None => {
                    let sign = if same { 1.0 } else { -1.0 };
                    let e = plus_or_minus(lf, values[pair], sign, values[pair + 1]);
                    let suffix = if same { "p" } else { "m" };
                    let l = step.bind(lf, &format!("{name}{pair}{suffix}"), e);
                    level_one.insert((pair, same), l);
                    l
                }
            };
            terms.push((local, s[pair]));
        }
        outputs.push(lf.model.graph.linear(0.0, &terms));
    }
    (step.done(), outputs)
}

/// `T_YX = ⟨A E_X Aᵀ, E_Y⟩ / 4` as exact polynomials in A's entries (`None`: zero).
fn mixing_matrix(
    lf: &mut LoweredFilter,
    basis: &[Mat4],
    a: &[[ExprId; 4]; 4],
) -> Vec<Vec<Option<ExprId>>> {
    let mut t = vec![vec![None; basis.len()]; basis.len()];
    for (x, ex) in basis.iter().enumerate() {
        // M = A E_X Aᵀ: M_ab = Σ_cd A_ac E_cd A_bd (E_X symmetric: both halves listed).
        let entries: Vec<((usize, usize), f64)> = (0..4)
            .flat_map(|c| (0..4).map(move |d| (c, d)))
            .filter(|&(c, d)| ex[c][d] != 0.0)
            .map(|(c, d)| ((c, d), ex[c][d]))
            .collect();
        let mut m = [[lf.model.graph.zero(); 4]; 4];
        for (ia, row) in m.iter_mut().enumerate() {
            for (ib, entry) in row.iter_mut().enumerate() {
                let terms: Vec<(ExprId, f64)> = entries
                    .iter()
                    .map(|&((c, d), s)| (lf.model.graph.mul(a[ia][c], a[ib][d]), s))
                    .collect();
                *entry = lf.model.graph.linear(0.0, &terms);
            }
        }
        for (y, ey) in basis.iter().enumerate() {
            let terms: Vec<(ExprId, f64)> = (0..4)
                .flat_map(|r| (0..4).map(move |c| (r, c)))
                .filter(|&(r, c)| ey[r][c] != 0.0)
                .map(|(r, c)| (m[r][c], ey[r][c] / 4.0))
                .collect();
            let e = lf.model.graph.linear(0.0, &terms);
            if !lf.model.graph.is_zero(e) {
                t[y][x] = Some(e);
            }
        }
    }
    t
}

/// A sum of products whose factor is a negated sum costs a negation: its sign goes out.
fn signed_product(lf: &mut LoweredFilter, coef: ExprId, x: ExprId) -> (ExprId, f64) {
    let negated = match lf.model.graph.node(coef) {
        Node::Add { constant, terms } => {
            constant.get() <= 0.0 && terms.iter().all(|&(_, k)| k.get() < 0.0)
        }
        _ => false,
    };
    if negated {
        let c = lf.model.graph.neg(coef);
        (lf.model.graph.mul(c, x), -1.0)
    } else {
        (lf.model.graph.mul(coef, x), 1.0)
    }
}

/// The steps computing `P_RR ← A P_RR Aᵀ` for the four `rows` through the basis (they
/// read `P_RR` as it is when they start, and write it). `a[r][c]` is A's entry for rows
/// `rows[r]`, `rows[c]`. `None` when the mixing is not sparse enough to pay.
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
    let (diag_types, off_types): (Vec<usize>, Vec<usize>) =
        (0..basis.len()).partition(|&x| is_diagonal(&basis[x]));
    let t = mixing_matrix(lf, &basis, a);
    if t.iter().flatten().filter(|e| e.is_some()).count() > MAX_MIXING_ENTRIES {
        return None;
    }
    let cov = |lf: &mut LoweredFilter, x: usize, y: usize| lf.cov(rows[x], rows[y]);
    let mut steps = Vec::new();

    // To the basis. Diagonal types: `c_X = ¼ Σ σ_a P_aa` (a butterfly); off-diagonal ones:
    // `c_X = ½ (σ P_ab + σ' P_cd)`. The values x_X below are `c_X / scale_X`, and T's
    // columns take the scale: ¼ for E₀, ±½ for the others (the sign keeps x_X from being
    // a negated sum).
    let diag_values = [0, 1, 2, 3].map(|k| cov(lf, k, k));
    let signs: Vec<[f64; 4]> = diag_types
        .iter()
        .map(|&x| [0, 1, 2, 3].map(|k| basis[x][k][k]))
        .collect();
    let (step, sums) = butterfly(lf, &format!("QB{tag}_d"), diag_values, &signs);
    steps.push(step);
    let mut x_value: BTreeMap<usize, (ExprId, f64)> = BTreeMap::new();
    for ((&x, &sum), s) in diag_types.iter().zip(&sums).zip(&signs) {
        let scale = match (x, s[0] < 0.0 && s[2] < 0.0) {
            (0, _) => 0.25,
            (_, true) => -0.5,
            (_, false) => 0.5,
        };
        let value = if x == 0 {
            sum
        } else {
            lf.model.graph.scale(sum, scale)
        };
        x_value.insert(x, (value, scale));
    }
    let mut pairs = Locals::new("quaternion block: pair sums");
    let mut pair_local: BTreeMap<PairKey, ExprId> = BTreeMap::new();
    for &x in &off_types {
        let [(p0, s0), (p1, s1)] = upper_entries(&basis[x])[..] else {
            return None;
        };
        let same = s0 == s1;
        let local = match pair_local.get(&(p0, p1, same)) {
            Some(&l) => l,
            None => {
                let (v0, v1) = (cov(lf, p0.0, p0.1), cov(lf, p1.0, p1.1));
                let e = plus_or_minus(lf, v0, s0 * s1, v1);
                let suffix = if same { "p" } else { "m" };
                let name = format!("QB{tag}_{}{}{}{}{suffix}", p0.0, p0.1, p1.0, p1.1);
                let l = pairs.bind(lf, &name, e);
                pair_local.insert((p0, p1, same), l);
                l
            }
        };
        x_value.insert(x, (lf.model.graph.scale(local, s0), 0.5));
    }
    steps.push(pairs.done());

    // Mixing: C'_Y = Σ_X (T_YX · scale_X) x_X.
    let mut coefs: Vec<Vec<(usize, ExprId)>> = t
        .iter()
        .map(|row| {
            row.iter()
                .enumerate()
                .filter_map(|(x, e)| e.map(|e| (x, lf.model.graph.scale(e, x_value[&x].1))))
                .collect()
        })
        .collect();
    if let Some((step, rewrite)) = shared_affine_part(lf, tag, &coefs) {
        steps.push(step);
        for (_, c) in coefs.iter_mut().flatten() {
            if let Some(&r) = rewrite.get(c) {
                *c = r;
            }
        }
    }
    let mixed: Vec<ExprId> = coefs
        .iter()
        .map(|row| {
            let terms: Vec<(ExprId, f64)> = row
                .iter()
                .map(|&(x, c)| signed_product(lf, c, x_value[&x].0))
                .collect();
            lf.model.graph.linear(0.0, &terms)
        })
        .collect();

    // Each off-diagonal coefficient may be held negated so that no new entry of P is a
    // negated sum: the cheapest of the 2⁶ choices, by op count.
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
    let off_positions: Vec<(usize, usize)> = (0..4)
        .flat_map(|a| (a + 1..4).map(move |b| (a, b)))
        .collect();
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
        for &(ia, ib) in &off_positions {
            roots.push(off_entry(lf, &flip, ia, ib));
        }
        let cost = cse(&lf.model.graph, &roots).op_count().total();
        if best.as_ref().is_none_or(|(c, _)| cost < *c) {
            best = Some((cost, flip));
        }
    }
    let flip = best.map(|(_, f)| f)?;
    let mut roots = Vec::new();
    let mut targets = Vec::new();
    for ((&e, &sym), &f) in mixed.iter().zip(&coef_syms).zip(&flip) {
        roots.push(lf.model.graph.scale(e, f));
        targets.push(Target::Local(lf.model.graph.symbol_id(sym)?));
    }
    steps.push(("quaternion block: coefficients mixed by A", roots, targets));

    // Back: P_ab = Σ_Y C'_Y E_Y[a][b] (the diagonal types are never flipped).
    let diag_coefs = [0, 1, 2, 3].map(|k| coef_syms[diag_types[k]]);
    let signs: Vec<[f64; 4]> = (0..4)
        .map(|k| [0, 1, 2, 3].map(|y| basis[diag_types[y]][k][k]))
        .collect();
    let (step, diag_new) = butterfly(lf, &format!("QB{tag}_b"), diag_coefs, &signs);
    steps.push(step);
    let mut roots = Vec::new();
    let mut targets = Vec::new();
    for (k, &e) in diag_new.iter().enumerate() {
        roots.push(e);
        targets.push(Target::Cov(lf.covariance.slot(rows[k], rows[k])?));
    }
    for &(ia, ib) in &off_positions {
        roots.push(off_entry(lf, &flip, ia, ib));
        targets.push(Target::Cov(lf.covariance.slot(rows[ia], rows[ib])?));
    }
    steps.push(("quaternion block: P_RR back from the basis", roots, targets));
    Some(steps)
}

/// A polynomial `c + Σ kᵢ mᵢ` over squares `mᵢ = sᵢ²` of symbols.
struct AffineInSquares {
    constant: f64,
    terms: Vec<(ExprId, f64)>,
}

impl AffineInSquares {
    fn of(lf: &LoweredFilter, e: ExprId) -> Option<Self> {
        let graph = &lf.model.graph;
        let Node::Add { constant, terms } = graph.node(e) else {
            return None;
        };
        let is_square = |m: ExprId| match graph.node(m) {
            Node::Mul { coef, factors } => {
                coef.get() == 1.0
                    && matches!(factors.as_slice(),
                        [(s, 2)] if matches!(graph.node(*s), Node::Symbol(_)))
            }
            _ => false,
        };
        terms.iter().all(|&(m, _)| is_square(m)).then(|| Self {
            constant: constant.get(),
            terms: terms.iter().map(|&(m, k)| (m, k.get())).collect(),
        })
    }

    fn coefficient(&self, m: ExprId) -> f64 {
        self.terms
            .iter()
            .find(|&&(t, _)| t == m)
            .map_or(0.0, |&(_, k)| k)
    }

    /// `(α, β, extra)` with `self = α + β (½ − ½ Σ squares) + extra`, extra one term or
    /// none: the coefficients other than extra's are all equal, to −β/2.
    fn on_kappa(&self, squares: &[ExprId]) -> Option<KappaForm> {
        let candidates = std::iter::once(None).chain(squares.iter().map(|&m| Some(m)));
        for extra in candidates {
            let rest: Vec<f64> = squares
                .iter()
                .filter(|&&m| Some(m) != extra)
                .map(|&m| self.coefficient(m))
                .collect();
            let Some(&k) = rest.first() else { continue };
            if k == 0.0 || rest.iter().any(|&r| r != k) {
                continue;
            }
            let beta = -2.0 * k;
            return Some(KappaForm {
                alpha: self.constant - beta * 0.5,
                beta,
                extra: extra
                    .map(|m| (m, self.coefficient(m) - k))
                    .filter(|&(_, e)| e != 0.0),
            });
        }
        None
    }
}

/// `α + β κ + extra`.
struct KappaForm {
    alpha: f64,
    beta: f64,
    extra: Option<(ExprId, f64)>,
}

/// Coefficients affine in the same squares (`½ + ½p² − ½q² − ½r²`, the diagonal of a
/// scaled rotation matrix, and `¼ + ¼(p² + q² + r²)`, its `|a|²/4`) rewritten on one
/// shared local `κ = ½ − ½ Σ mᵢ`: each becomes `α + β κ + e mⱼ`, one or two operations
/// instead of four. Returns the step computing the squares and κ, and the rewrites;
/// `None` when fewer than two coefficients take the form.
fn shared_affine_part(
    lf: &mut LoweredFilter,
    tag: &str,
    coefs: &[Vec<(usize, ExprId)>],
) -> Option<(StepParts, BTreeMap<ExprId, ExprId>)> {
    let mut polys: BTreeMap<ExprId, AffineInSquares> = BTreeMap::new();
    for &(_, c) in coefs.iter().flatten() {
        if let Some(p) = AffineInSquares::of(lf, c) {
            polys.insert(c, p);
        }
    }
    let mut squares: Vec<ExprId> = polys
        .values()
        .flat_map(|p| p.terms.iter().map(|&(m, _)| m))
        .collect();
    squares.sort_unstable();
    squares.dedup();
    let forms: Vec<(ExprId, KappaForm)> = polys
        .iter()
        .filter_map(|(&e, p)| p.on_kappa(&squares).map(|f| (e, f)))
        .collect();
    if forms.len() < 2 {
        return None;
    }
    let mut step = Locals::new("quaternion block: the shared part of A's rotation");
    let square_local: BTreeMap<ExprId, ExprId> = squares
        .iter()
        .enumerate()
        .map(|(n, &m)| (m, step.bind(lf, &format!("QB{tag}_sq{n}"), m)))
        .collect();
    let kappa_terms: Vec<(ExprId, f64)> = squares.iter().map(|&m| (m, -0.5)).collect();
    let kappa = lf.model.graph.linear(0.5, &kappa_terms);
    let kappa = step.bind(lf, &format!("QB{tag}_kappa"), kappa);
    let mut rewrite = BTreeMap::new();
    for (e, form) in forms {
        let mut terms = vec![(kappa, form.beta)];
        if let Some((m, k)) = form.extra {
            terms.push((square_local[&m], k));
        }
        rewrite.insert(e, lf.model.graph.linear(form.alpha, &terms));
    }
    Some((step.done(), rewrite))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_basis_is_symmetric_orthogonal_signed_permutations() {
        let b = basis();
        for (x, m) in b.iter().enumerate() {
            for (r, row) in m.iter().enumerate() {
                assert_eq!(row.iter().filter(|&&v| v != 0.0).count(), 1, "E{x} row {r}");
                for (c, &v) in row.iter().enumerate() {
                    assert_eq!(v, m[c][r], "E{x} symmetric");
                }
            }
            for (y, n) in b.iter().enumerate() {
                let dot: f64 = m
                    .iter()
                    .flatten()
                    .zip(n.iter().flatten())
                    .map(|(p, q)| p * q)
                    .sum();
                assert_eq!(dot, if x == y { 4.0 } else { 0.0 }, "⟨E{x}, E{y}⟩");
            }
        }
    }

    #[test]
    fn four_basis_matrices_are_diagonal_and_six_have_two_symmetric_pairs() {
        let (diagonal, off): (Vec<Mat4>, Vec<Mat4>) = basis().into_iter().partition(is_diagonal);
        assert_eq!(diagonal.len(), 4);
        for m in off {
            assert_eq!(upper_entries(&m).len(), 2);
        }
    }
}
