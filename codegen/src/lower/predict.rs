//! Lowering of `predict`: `x ← f(x)`, `P ← F P Fᵀ + Qd` on the stored triangle only.
//!
//! Three strategies are built and the one with fewer ops is kept (deterministically):
//! - *chained*: F is factored into elementary factors, each the identity but for one group
//!   of rows, applied one after the other to P in place (see [`chained`]);
//! - *staged*: the non-trivial entries of F become locals, then the needed entries of
//!   `M = F P` (only rows of F that are not unit rows), then each stored entry of the new P
//!   is `Σ_k F_ak M_bk` over the sparser of its two rows `a`, `b` of F;
//! - *expanded*: every new entry `Σ_kl F_ik P_kl F_jl` built in the DAG at once and CSE'd.

use std::collections::BTreeMap;

use estimator_spec::model::NoiseKind;

use super::{
    quaternion_basis, LoweredFilter, PredictFn, PredictStrategy, Renormalize, Step, Target,
};
use crate::elaborate::SparseRow;
use crate::sym::{cse, ExprId, Node, SymbolId};

/// `predict` by `strategy` (`None`: the chained strategy asked for, and not applicable).
pub(super) fn lower(
    lf: &mut LoweredFilter,
    f_rows: &[SparseRow],
    renormalize: Vec<Renormalize>,
    strategy: PredictStrategy,
) -> Option<PredictFn> {
    match strategy {
        PredictStrategy::Chained => return chained(lf, f_rows, renormalize),
        PredictStrategy::Staged => return Some(staged(lf, f_rows, renormalize)),
        PredictStrategy::Expanded => return Some(expanded(lf, f_rows, renormalize)),
        PredictStrategy::Cheapest => {}
    }
    let chained = chained(lf, f_rows, renormalize.clone());
    let staged = staged(lf, f_rows, renormalize.clone());
    let expanded = expanded(lf, f_rows, renormalize);
    let cost = |p: &PredictFn| {
        p.steps
            .iter()
            .map(|s| s.program.op_count().total())
            .sum::<usize>()
    };
    if std::env::var_os("ESTC_DEBUG_PREDICT").is_some() {
        eprintln!(
            "predict strategies: chained {} staged {} expanded {}",
            chained.as_ref().map_or(0, cost),
            cost(&staged),
            cost(&expanded)
        );
    }
    // Ties go to the earlier strategy of this list.
    let mut best = staged;
    if cost(&expanded) < cost(&best) {
        best = expanded;
    }
    if let Some(c) = chained {
        if cost(&c) <= cost(&best) {
            best = c;
        }
    }
    Some(best)
}

/// States whose next value differs from their current value, and their `f`.
fn moved(lf: &LoweredFilter) -> Vec<(usize, ExprId)> {
    lf.model
        .next_state
        .iter()
        .enumerate()
        .filter(|&(i, &f)| f != lf.model.symbols.states[i])
        .map(|(i, &f)| (i, f))
        .collect()
}

/// `Qd_ii`: `dt·qc` for a density, `q` for a discrete variance.
fn process_noise(lf: &mut LoweredFilter, i: usize) -> Option<ExprId> {
    let q = lf.noise_params[i]?;
    let block = lf
        .spec
        .states
        .iter()
        .find(|b| b.offset <= i && i < b.offset + b.len())?;
    let kind = block.noise.as_ref()?.kind;
    Some(match kind {
        NoiseKind::Density => {
            let dt = lf.model.symbols.dt;
            lf.model.graph.mul(dt, q)
        }
        NoiseKind::Variance => q,
    })
}

/// The moved states, their `f` as program roots and their targets.
fn next_state_roots(lf: &LoweredFilter) -> (Vec<usize>, Vec<ExprId>, Vec<Target>) {
    let moved = moved(lf);
    let states = moved.iter().map(|&(i, _)| i).collect();
    let roots = moved.iter().map(|&(_, f)| f).collect();
    let targets = moved.iter().map(|&(i, _)| Target::State(i)).collect();
    (states, roots, targets)
}

/// The first steps of the staged and chained strategies: x⁺ and the compound entries of
/// F (as locals), evaluated at the prior state. Returns the moved states, F with its
/// compound entries replaced by their locals, and the steps.
fn next_state_and_f(
    lf: &mut LoweredFilter,
    f_rows: &[SparseRow],
) -> (Vec<usize>, Vec<SparseRow>, Vec<Step>) {
    let (moved, mut roots, mut targets) = next_state_roots(lf);
    let mut f_local: Vec<SparseRow> = Vec::with_capacity(f_rows.len());
    // An entry that is another's negation (Ω's skew-symmetry) reuses its local, negated:
    // the sign goes into the additions that use it.
    let mut local_of: BTreeMap<ExprId, ExprId> = BTreeMap::new();
    for (i, row) in f_rows.iter().enumerate() {
        let mut local_row = Vec::with_capacity(row.len());
        for &(k, e) in row {
            let simple = matches!(lf.model.graph.node(e), Node::Const(_) | Node::Symbol(_));
            if simple {
                local_row.push((k, e));
                continue;
            }
            let (base, sign) = sign_split(lf, e);
            let negative = sign < 0.0;
            let sym = match local_of.get(&base) {
                Some(&sym) => sym,
                None => {
                    let sym = lf.model.graph.symbol(&format!("F{i}_{k}"));
                    roots.push(base);
                    targets.push(Target::Local(symbol_id(lf, sym)));
                    local_of.insert(base, sym);
                    sym
                }
            };
            let value = if negative {
                lf.model.graph.neg(sym)
            } else {
                sym
            };
            local_row.push((k, value));
        }
        f_local.push(local_row);
    }
    // A row linear in its own block's states (`q⁺ = (I + Te/2 Ω(w)) q`) is `F_RR x_R`:
    // with the entries of F as locals, one product per entry (a step of its own, after
    // the one computing them).
    let (mut first_roots, mut first_targets) = (Vec::new(), Vec::new());
    let (mut linear_roots, mut linear_targets) = (Vec::new(), Vec::new());
    for (root, target) in roots.into_iter().zip(targets) {
        let linear = match target {
            Target::State(i) => linear_in_own_block(lf, f_rows, &f_local, i),
            _ => None,
        };
        match linear {
            Some(e) => {
                linear_roots.push(e);
                linear_targets.push(target);
            }
            None => {
                first_roots.push(root);
                first_targets.push(target);
            }
        }
    }
    let (roots, targets) = (first_roots, first_targets);
    let mut steps = vec![Step {
        label: "x⁺ = f(x) and the non-constant entries of F",
        program: cse(&lf.model.graph, &roots),
        targets,
        load_cov: false,
    }];
    if !linear_roots.is_empty() {
        steps.push(Step {
            label: "x⁺ = F_RR x_R (rows linear in their own block)",
            program: cse(&lf.model.graph, &linear_roots),
            targets: linear_targets,
            load_cov: false,
        });
    }
    (moved, f_local, steps)
}

/// `Σ_k F_ik x_k` over the states k of row i's own block, with F's entries as `f_local`
/// has them, when that sum is `f_i` itself (f_i homogeneous of degree one in the block:
/// Euler's identity); `None` otherwise.
fn linear_in_own_block(
    lf: &mut LoweredFilter,
    f_rows: &[SparseRow],
    f_local: &[SparseRow],
    i: usize,
) -> Option<ExprId> {
    let block = lf
        .spec
        .states
        .iter()
        .find(|b| b.offset <= i && i < b.offset + b.len())?;
    let own = block.offset..block.offset + block.len();
    let states = lf.model.symbols.states.clone();
    let mut exact = Vec::new();
    let mut with_locals = Vec::new();
    for (&(k, e), &(_, local)) in f_rows[i].iter().zip(&f_local[i]) {
        if own.contains(&k) {
            exact.push(lf.model.graph.mul(e, states[k]));
            with_locals.push(lf.model.graph.mul(local, states[k]));
        }
    }
    let exact = lf.model.graph.sum(&exact);
    (exact == lf.model.next_state[i]).then(|| lf.model.graph.sum(&with_locals))
}

/// The *chained* strategy. The moved rows of F are grouped (rows that reference each
/// other's columns, directly or not, form one group) and the groups ordered so that a
/// group is applied while the columns it references still hold their prior values; then
/// `F = F_last ⋯ F_first` where each factor is the identity but for one group's rows
/// (shears free at the same time, `r_i += Te v_i` for each axis, are one factor). A
/// group whose own block is not the identity and that also references other columns is
/// split once more, `[F_RR F_RC] = [I F_RC] · [F_RR 0]`: first `x_R ← F_RR x_R`, then
/// `x_R ← x_R + F_RC x_C`. Each factor `A` updates P in place, `P ← A P Aᵀ`:
/// 1. `U = A_R· P_·R` where the group's own block needs it (locals, from the prior P);
/// 2. per column `j` outside the group, `P_Rj ← A_R· P_·j`;
/// 3. the group's block, `P_RR ← U A_RRᵀ + P_RC A_RCᵀ` with the new `P_RC` of stage 2
///    (a 4×4 block-only factor, the quaternion's, instead in the quaternion basis when
///    that is cheaper: [`quaternion_basis`]).
///
/// Then `P_ii += Qd_ii`; last, products shared by several steps are computed once
/// ([`share_products`]). `None` when an intermediate product would leave the stored
/// pattern (the pattern is closed under F, not necessarily under each factor).
fn chained(
    lf: &mut LoweredFilter,
    f_rows: &[SparseRow],
    renormalize: Vec<Renormalize>,
) -> Option<PredictFn> {
    let (moved, f_local, first) = next_state_and_f(lf, f_rows);
    let mut in_place: Vec<InPlace> = Vec::new();
    let steps = &mut in_place;
    let n = f_local.len();
    let is_moved: Vec<bool> = (0..n).map(|i| !is_unit_row(lf, i, &f_local[i])).collect();
    // reach[i][k]: moved row i references moved row k's column, directly or not.
    let mut reach = vec![vec![false; n]; n];
    for i in (0..n).filter(|&i| is_moved[i]) {
        for &(k, _) in &f_local[i] {
            if k != i && is_moved[k] {
                reach[i][k] = true;
            }
        }
    }
    for k in 0..n {
        let via_k = reach[k].clone();
        for row in reach.iter_mut().filter(|row| row[k]) {
            for (r, &v) in row.iter_mut().zip(&via_k) {
                *r |= v;
            }
        }
    }
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut grouped = vec![false; n];
    for i in (0..n).filter(|&i| is_moved[i]) {
        if grouped[i] {
            continue;
        }
        let group: Vec<usize> = (i..n)
            .filter(|&k| k == i || (reach[i][k] && reach[k][i]))
            .collect();
        for &k in &group {
            grouped[k] = true;
        }
        groups.push(group);
    }
    // A group is applied once no group still to apply references its columns. Shears
    // free at the same time (`r_i += Te v_i` for every i) are applied as one factor: they
    // commute, and one shear's block sums the terms of equal coefficients across them.
    let shear_group = |rows: &[usize]| is_shear(lf, rows, rows.iter().map(|&i| &f_local[i]));
    let mut order: Vec<Vec<usize>> = Vec::with_capacity(groups.len());
    while !groups.is_empty() {
        let is_free = |g: usize| {
            groups.iter().enumerate().all(|(h, other)| {
                h == g
                    || !other
                        .iter()
                        .any(|&i| groups[g].iter().any(|&k| reach[i][k]))
            })
        };
        let free = (0..groups.len()).find(|&g| is_free(g))?;
        let mut merged: Vec<usize> = vec![free];
        if shear_group(&groups[free]) {
            // Free groups reference none of each other's rows (a referenced group is not
            // free), so the shears merged stay one shear.
            merged.extend(
                (free + 1..groups.len()).filter(|&g| is_free(g) && shear_group(&groups[g])),
            );
        }
        let mut rows: Vec<usize> = merged.iter().flat_map(|&g| groups[g].clone()).collect();
        rows.sort_unstable();
        for &g in merged.iter().rev() {
            groups.remove(g);
        }
        order.push(rows);
    }
    for (g, rows) in order.iter().enumerate() {
        let own = |k: usize| rows.contains(&k);
        // True as well for rows with no entry in their own block (`x⁺ = F_RC x_C`): such a
        // group is applied whole, never split (its "block" factor would zero the rows).
        let identity_block = rows.iter().all(|&i| {
            f_local[i]
                .iter()
                .filter(|&&(k, _)| own(k))
                .all(|&(k, e)| k == i && lf.model.graph.is_one(e))
        });
        let references_others = rows
            .iter()
            .any(|&i| f_local[i].iter().any(|&(k, _)| !own(k)));
        let whole: Vec<SparseRow> = rows.iter().map(|&i| f_local[i].clone()).collect();
        if identity_block || !references_others {
            apply_factor(lf, steps, &format!("{g}"), rows, &whole)?;
        } else {
            let one = lf.model.graph.one();
            let block: Vec<SparseRow> = whole
                .iter()
                .map(|row| row.iter().copied().filter(|&(k, _)| own(k)).collect())
                .collect();
            let shear: Vec<SparseRow> = rows
                .iter()
                .zip(&whole)
                .map(|(&i, row)| {
                    let mut r = vec![(i, one)];
                    r.extend(row.iter().copied().filter(|&(k, _)| !own(k)));
                    r.sort_by_key(|&(k, _)| k);
                    r
                })
                .collect();
            apply_factor(lf, steps, &format!("{g}a"), rows, &block)?;
            apply_factor(lf, steps, &format!("{g}b"), rows, &shear)?;
        }
    }
    // Qd on the diagonal.
    let mut roots = Vec::new();
    let mut targets = Vec::new();
    for i in 0..n {
        if let (Some(q), Some(slot)) = (process_noise(lf, i), lf.covariance.slot(i, i)) {
            let p = lf.cov(i, i);
            roots.push(lf.model.graph.add(p, q));
            targets.push(Target::Cov(slot));
        }
    }
    push_in_place(steps, "P += Qd (diagonal)", roots, targets);
    share_products(lf, &mut in_place);
    let mut steps = first;
    steps.extend(in_place.into_iter().map(|s| Step {
        label: s.label,
        program: cse(&lf.model.graph, &s.roots),
        targets: s.targets,
        load_cov: true,
    }));
    Some(PredictFn {
        steps,
        moved_states: moved,
        renormalize,
    })
}

/// `P ← A P Aᵀ` in place for a factor `A`, the identity but for `rows` (whose entries are
/// `a_rows`), as the three stages described at [`chained`].
fn apply_factor(
    lf: &mut LoweredFilter,
    steps: &mut Vec<InPlace>,
    tag: &str,
    rows: &[usize],
    a_rows: &[SparseRow],
) -> Option<()> {
    let own = |k: usize| rows.contains(&k);
    // A shear (`x_R += A_RC x_C`, the group's own block the identity) has a cheaper
    // block: `P_ij + Σ A_ic P_cj + Σ A_jc P'_ic`, old `P_cj` and new `P'_ic`, with the
    // terms of equal coefficients (up to sign) summed before their one product.
    if is_shear(lf, rows, a_rows) {
        return apply_shear(lf, steps, tag, rows, a_rows);
    }
    // Stage 1: U_im = A_i· P_·m for the block entries that stage 3 needs.
    let mut u_value: BTreeMap<(usize, usize), ExprId> = BTreeMap::new();
    let mut u_roots = Vec::new();
    let mut u_targets = Vec::new();
    for (x, &i) in rows.iter().enumerate() {
        for a_row in &a_rows[x..] {
            for &(m, _) in a_row.iter().filter(|&&(m, _)| own(m)) {
                if u_value.contains_key(&(i, m)) {
                    continue;
                }
                let e = row_times_column(lf, &a_rows[x], m);
                let value = if matches!(lf.model.graph.node(e), Node::Const(_) | Node::Symbol(_)) {
                    e
                } else {
                    let sym = lf.model.graph.symbol(&format!("U{tag}_{i}_{m}"));
                    u_roots.push(e);
                    u_targets.push(Target::Local(symbol_id(lf, sym)));
                    sym
                };
                u_value.insert((i, m), value);
            }
        }
    }
    // Stage 3 (built now, pushed after stage 2): the block, P_RR = U A_RRᵀ + P_RC A_RCᵀ
    // with the new P_RC of stage 2.
    let mut block_roots = Vec::new();
    let mut block_targets = Vec::new();
    for (x, &i) in rows.iter().enumerate() {
        for (y, &j) in rows.iter().enumerate().skip(x) {
            let terms: Vec<ExprId> = a_rows[y]
                .iter()
                .map(|&(m, a)| {
                    let v = if own(m) {
                        u_value[&(i, m)]
                    } else {
                        lf.cov(i, m)
                    };
                    lf.model.graph.mul(v, a)
                })
                .collect();
            let e = lf.model.graph.sum(&terms);
            new_entry(lf, &mut block_roots, &mut block_targets, i, j, e)?;
        }
    }
    // A 4×4 block-only factor may be cheaper in the quaternion basis (it reads the block
    // as stage 2 leaves it: unchanged, stage 2 writes the other columns).
    let cost =
        |lf: &LoweredFilter, roots: &[ExprId]| cse(&lf.model.graph, roots).op_count().total();
    let basis = block_matrix(lf, rows, a_rows)
        .and_then(|a| quaternion_basis::conjugate(lf, tag, rows, &a))
        .filter(|parts| {
            let basis: usize = parts.iter().map(|(_, r, _)| cost(lf, r)).sum();
            basis < cost(lf, &u_roots) + cost(lf, &block_roots)
        });
    if basis.is_none() {
        push_in_place(steps, "factor: U = A P (its own block)", u_roots, u_targets);
    }
    // Stage 2: the group's rows, one column outside the group at a time.
    update_columns(
        lf,
        steps,
        rows,
        a_rows,
        "factor: P_Rj = A_R P_j (one column)",
    )?;
    match basis {
        Some(parts) => {
            for (label, roots, targets) in parts {
                push_in_place(steps, label, roots, targets);
            }
        }
        None => push_in_place(
            steps,
            "factor: P_RR = U A_RRᵀ + P_RC A_RCᵀ",
            block_roots,
            block_targets,
        ),
    }
    Some(())
}

/// A factor's 4×4 own block as a dense matrix, when its rows are four and reference no
/// other column.
fn block_matrix(
    lf: &mut LoweredFilter,
    rows: &[usize],
    a_rows: &[SparseRow],
) -> Option<[[ExprId; 4]; 4]> {
    if rows.len() != 4 {
        return None;
    }
    let zero = lf.model.graph.zero();
    let mut a = [[zero; 4]; 4];
    for (r, row) in a_rows.iter().enumerate() {
        for &(m, e) in row {
            let c = rows.iter().position(|&k| k == m)?;
            a[r][c] = e;
        }
    }
    Some(a)
}

/// Whether the factor of `rows` (entries `a_rows`, in the same order) is a shear: each
/// row's only entry in the group's own columns is its unit diagonal.
fn is_shear<'a>(
    lf: &LoweredFilter,
    rows: &[usize],
    a_rows: impl IntoIterator<Item = &'a SparseRow>,
) -> bool {
    rows.iter().zip(a_rows).all(|(&i, row)| {
        row.iter()
            .filter(|&&(m, _)| rows.contains(&m))
            .map(|&(m, a)| (m, lf.model.graph.is_one(a)))
            .eq([(i, true)])
    })
}

/// [`apply_factor`] for a shear: stage 1 keeps the old `P_cj` that stage 2 overwrites
/// and stage 3 needs; stage 3 groups the terms by coefficient.
fn apply_shear(
    lf: &mut LoweredFilter,
    steps: &mut Vec<InPlace>,
    tag: &str,
    rows: &[usize],
    a_rows: &[SparseRow],
) -> Option<()> {
    let own = |k: usize| rows.contains(&k);
    let outside = |row: &SparseRow| -> Vec<(usize, ExprId)> {
        row.iter().copied().filter(|&(m, _)| !own(m)).collect()
    };
    // Stage 1: the old P_cj (c outside the group, j in it) that stage 3 reads.
    let mut saved: BTreeMap<(usize, usize), ExprId> = BTreeMap::new();
    let mut roots = Vec::new();
    let mut targets = Vec::new();
    for (x, _) in rows.iter().enumerate() {
        for &j in &rows[x..] {
            for (c, _) in outside(&a_rows[x]) {
                let old = lf.cov(c, j);
                if saved.contains_key(&(c, j)) || lf.model.graph.is_zero(old) {
                    continue;
                }
                let sym = lf.model.graph.symbol(&format!("S{tag}_{c}_{j}"));
                roots.push(old);
                targets.push(Target::Local(symbol_id(lf, sym)));
                saved.insert((c, j), sym);
            }
        }
    }
    push_in_place(
        steps,
        "shear: the old entries its block needs",
        roots,
        targets,
    );
    // Stage 2: the group's rows, one column outside the group at a time (the row's own
    // unit entry gives the `P_ij` term).
    update_columns(
        lf,
        steps,
        rows,
        a_rows,
        "shear: P_Rj += A_RC P_Cj (one column)",
    )?;
    // Stage 3: the block.
    let mut roots = Vec::new();
    let mut targets = Vec::new();
    for (x, &i) in rows.iter().enumerate() {
        for (y, &j) in rows.iter().enumerate().skip(x) {
            // coefficient base → Σ sign · value
            let mut groups: BTreeMap<ExprId, Vec<(ExprId, f64)>> = BTreeMap::new();
            for (c, a) in outside(&a_rows[x]) {
                if let Some(&old) = saved.get(&(c, j)) {
                    let (base, sign) = sign_split(lf, a);
                    groups.entry(base).or_default().push((old, sign));
                }
            }
            for (c, a) in outside(&a_rows[y]) {
                let new = lf.cov(i, c);
                if !lf.model.graph.is_zero(new) {
                    let (base, sign) = sign_split(lf, a);
                    groups.entry(base).or_default().push((new, sign));
                }
            }
            let mut terms = vec![lf.cov(i, j)];
            for (base, mut values) in groups {
                // Keep the inner sum's first term positive: the sign goes into the outer sum.
                let flip = values.first().is_some_and(|&(_, sign)| sign < 0.0);
                if flip {
                    for v in &mut values {
                        v.1 = -v.1;
                    }
                }
                let inner = lf.model.graph.linear(0.0, &values);
                let term = lf.model.graph.mul(base, inner);
                terms.push(if flip { lf.model.graph.neg(term) } else { term });
            }
            let e = lf.model.graph.sum(&terms);
            new_entry(lf, &mut roots, &mut targets, i, j, e)?;
        }
    }
    push_in_place(
        steps,
        "shear: P_RR += A_RC P_CR + P_RC A_RCᵀ",
        roots,
        targets,
    );
    Some(())
}

/// `Σ_l A_il P_lj` for one row of a factor and one column of the current P.
fn row_times_column(lf: &mut LoweredFilter, row: &SparseRow, j: usize) -> ExprId {
    let terms: Vec<ExprId> = row
        .iter()
        .map(|&(l, a)| {
            let p = lf.cov(l, j);
            lf.model.graph.mul(a, p)
        })
        .collect();
    lf.model.graph.sum(&terms)
}

/// Stage 2 of a factor: `P_Rj ← A_R P_·j` for every column j outside the group, one step
/// per column; `None` when an entry would leave the stored pattern.
fn update_columns(
    lf: &mut LoweredFilter,
    steps: &mut Vec<InPlace>,
    rows: &[usize],
    a_rows: &[SparseRow],
    label: &'static str,
) -> Option<()> {
    for j in (0..lf.spec.state_len()).filter(|j| !rows.contains(j)) {
        let mut roots = Vec::new();
        let mut targets = Vec::new();
        for (row, &i) in a_rows.iter().zip(rows) {
            let e = row_times_column(lf, row, j);
            new_entry(lf, &mut roots, &mut targets, i, j, e)?;
        }
        push_in_place(steps, label, roots, targets);
    }
    Some(())
}

/// `(base, sign)` with `a = sign · base` and `base` not a negated product.
fn sign_split(lf: &mut LoweredFilter, a: ExprId) -> (ExprId, f64) {
    let negative = match lf.model.graph.node(a) {
        Node::Mul { coef, .. } => coef.get() < 0.0,
        Node::Const(v) => v.get() < 0.0,
        _ => false,
    };
    if negative {
        (lf.model.graph.neg(a), -1.0)
    } else {
        (a, 1.0)
    }
}

/// Records `e` as the new value of entry (i, j): nothing when it is the entry itself;
/// `None` when the entry is not stored but `e` is not structurally zero.
fn new_entry(
    lf: &mut LoweredFilter,
    roots: &mut Vec<ExprId>,
    targets: &mut Vec<Target>,
    i: usize,
    j: usize,
    e: ExprId,
) -> Option<()> {
    match lf.covariance.slot(i, j) {
        Some(slot) => {
            if e != lf.cov(i, j) {
                roots.push(e);
                targets.push(Target::Cov(slot));
            }
            Some(())
        }
        None if lf.model.graph.is_zero(e) => Some(()),
        None => None,
    }
}

/// A step of the chained strategy before its CSE: it reads the covariance as it is when
/// the step starts.
struct InPlace {
    label: &'static str,
    roots: Vec<ExprId>,
    targets: Vec<Target>,
}

/// Appends an in-place step.
fn push_in_place(
    steps: &mut Vec<InPlace>,
    label: &'static str,
    roots: Vec<ExprId>,
    targets: Vec<Target>,
) {
    if !roots.is_empty() {
        steps.push(InPlace {
            label,
            roots,
            targets,
        });
    }
}

/// CSE across in-place steps: a product of symbols that several steps compute from the
/// same values (a covariance entry not rewritten in between: `hq·P_w1w2` in two columns'
/// steps, `Te·P_v1v2` in two shears) is computed once, in a step of its own just before
/// the first step that needs it, and read as a local by all of them.
fn share_products(lf: &mut LoweredFilter, steps: &mut Vec<InPlace>) {
    let slot_of: BTreeMap<ExprId, usize> = lf
        .cov_symbols
        .iter()
        .enumerate()
        .map(|(k, &e)| (e, k))
        .collect();
    // (product, the versions of the entries it reads) → the steps computing it.
    type Key = (ExprId, Vec<(usize, usize)>);
    let mut users: BTreeMap<Key, Vec<usize>> = BTreeMap::new();
    let mut version = vec![0usize; lf.cov_symbols.len()];
    for (s, step) in steps.iter().enumerate() {
        for e in lf.model.graph.reachable(&step.roots, |_| true) {
            let Node::Mul { coef, factors } = lf.model.graph.node(e) else {
                continue;
            };
            let all_symbols = factors
                .iter()
                .all(|&(f, p)| p == 1 && matches!(lf.model.graph.node(f), Node::Symbol(_)));
            if coef.get() != 1.0 || !all_symbols {
                continue;
            }
            let read: Vec<(usize, usize)> = factors
                .iter()
                .filter_map(|(f, _)| slot_of.get(f).map(|&k| (k, version[k])))
                .collect();
            if !read.is_empty() {
                users.entry((e, read)).or_default().push(s);
            }
        }
        for t in &step.targets {
            if let Target::Cov(k) = *t {
                version[k] += 1;
            }
        }
    }
    // step index → (the products its prelude computes, the locals that hold them)
    let mut prelude: BTreeMap<usize, (Vec<ExprId>, Vec<Target>)> = BTreeMap::new();
    let mut replace: Vec<BTreeMap<ExprId, ExprId>> = vec![BTreeMap::new(); steps.len()];
    // One name per shared value (the same product of other entry versions is another).
    let shared = users.into_iter().filter(|(_, at)| at.len() > 1);
    for (n, ((e, _), at)) in shared.enumerate() {
        let local = lf.model.graph.symbol(&format!("C{n}"));
        let (roots, targets) = prelude.entry(at[0]).or_default();
        roots.push(e);
        targets.push(Target::Local(symbol_id(lf, local)));
        for s in at {
            replace[s].insert(e, local);
        }
    }
    for (step, map) in steps.iter_mut().zip(&replace) {
        if !map.is_empty() {
            step.roots = lf.model.graph.replace_nodes(&step.roots, map);
        }
    }
    for (s, (roots, targets)) in prelude.into_iter().rev() {
        steps.insert(
            s,
            InPlace {
                label: "products shared by later steps",
                roots,
                targets,
            },
        );
    }
}

fn is_unit_row(lf: &LoweredFilter, i: usize, row: &SparseRow) -> bool {
    row.len() == 1 && row[0].0 == i && lf.model.graph.is_one(row[0].1)
}

fn staged(
    lf: &mut LoweredFilter,
    f_rows: &[SparseRow],
    renormalize: Vec<Renormalize>,
) -> PredictFn {
    let (moved, f_local, mut steps) = next_state_and_f(lf, f_rows);

    // Step 2: the entries of M = F P that the new triangle needs.
    let entries = lf.covariance.entries.clone();
    let mut plan = Vec::with_capacity(entries.len());
    let mut m_needed: BTreeMap<(usize, usize), ()> = BTreeMap::new();
    for &(i, j) in &entries {
        let (a, b) = if f_local[j].len() < f_local[i].len() {
            (j, i)
        } else {
            (i, j)
        };
        plan.push((a, b));
        if !is_unit_row(lf, b, &f_local[b]) {
            for &(k, _) in &f_local[a] {
                m_needed.insert((b, k), ());
            }
        }
    }
    let mut m_value: BTreeMap<(usize, usize), ExprId> = BTreeMap::new();
    let mut roots = Vec::new();
    let mut targets = Vec::new();
    for &(b, k) in m_needed.keys() {
        let row = f_local[b].clone();
        let terms: Vec<ExprId> = row
            .iter()
            .map(|&(l, f)| {
                let p = lf.cov(l, k);
                lf.model.graph.mul(f, p)
            })
            .collect();
        let e = lf.model.graph.sum(&terms);
        if matches!(lf.model.graph.node(e), Node::Const(_) | Node::Symbol(_)) {
            m_value.insert((b, k), e);
        } else {
            let sym = lf.model.graph.symbol(&format!("M{b}_{k}"));
            roots.push(e);
            targets.push(Target::Local(symbol_id(lf, sym)));
            m_value.insert((b, k), sym);
        }
    }
    if !roots.is_empty() {
        steps.push(Step {
            label: "M = F P (entries used below)",
            program: cse(&lf.model.graph, &roots),
            targets,
            load_cov: false,
        });
    }

    // Step 3: the new triangle.
    let mut roots = Vec::new();
    let mut targets = Vec::new();
    for (slot, (&(i, j), &(a, b))) in entries.iter().zip(&plan).enumerate() {
        let unit_b = is_unit_row(lf, b, &f_local[b]);
        let row = f_local[a].clone();
        let mut terms: Vec<ExprId> = row
            .iter()
            .map(|&(k, f)| {
                let m = if unit_b {
                    lf.cov(b, k)
                } else {
                    m_value[&(b, k)]
                };
                lf.model.graph.mul(f, m)
            })
            .collect();
        if i == j {
            if let Some(q) = process_noise(lf, i) {
                terms.push(q);
            }
        }
        roots.push(lf.model.graph.sum(&terms));
        targets.push(Target::Cov(slot));
    }
    steps.push(Step {
        label: "P⁺ = M Fᵀ + Qd (stored triangle)",
        program: cse(&lf.model.graph, &roots),
        targets,
        load_cov: false,
    });
    PredictFn {
        steps,
        moved_states: moved,
        renormalize,
    }
}

fn expanded(
    lf: &mut LoweredFilter,
    f_rows: &[SparseRow],
    renormalize: Vec<Renormalize>,
) -> PredictFn {
    let (moved, mut roots, mut targets) = next_state_roots(lf);
    let entries = lf.covariance.entries.clone();
    for (slot, &(i, j)) in entries.iter().enumerate() {
        let mut terms = Vec::new();
        for &(k, fik) in &f_rows[i] {
            for &(l, fjl) in &f_rows[j] {
                let p = lf.cov(k, l);
                let t = lf.model.graph.product(&[fik, p, fjl]);
                terms.push(t);
            }
        }
        if i == j {
            if let Some(q) = process_noise(lf, i) {
                terms.push(q);
            }
        }
        roots.push(lf.model.graph.sum(&terms));
        targets.push(Target::Cov(slot));
    }
    PredictFn {
        steps: vec![Step {
            label: "x⁺ = f(x); P⁺ = F P Fᵀ + Qd expanded",
            program: cse(&lf.model.graph, &roots),
            targets,
            load_cov: false,
        }],
        moved_states: moved,
        renormalize,
    }
}

fn symbol_id(lf: &LoweredFilter, e: ExprId) -> SymbolId {
    lf.model.graph.symbol_id(e).expect("a fresh symbol")
}
