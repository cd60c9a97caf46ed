//! Lowering of `predict`: `x ← f(x)`, `P ← F P Fᵀ + Qd` on the stored triangle only.
//!
//! Two strategies are built and the one with fewer ops is kept (deterministically):
//! - *staged*: the non-trivial entries of F become locals, then the needed entries of
//!   `M = F P` (only rows of F that are not unit rows), then each stored entry of the new P
//!   is `Σ_k F_ak M_bk` over the sparser of its two rows `a`, `b` of F;
//! - *expanded*: every new entry `Σ_kl F_ik P_kl F_jl` built in the DAG at once and CSE'd.

use std::collections::BTreeMap;

use estimator_spec::model::NoiseKind;

use super::{LoweredFilter, PredictFn, Renormalize, Step, Target};
use crate::elaborate::SparseRow;
use crate::sym::{cse, ExprId, Node, SymbolId};

pub(super) fn lower(
    lf: &mut LoweredFilter,
    f_rows: &[SparseRow],
    renormalize: Vec<Renormalize>,
) -> PredictFn {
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
            "predict strategies: staged {} expanded {}",
            cost(&staged),
            cost(&expanded)
        );
    }
    if cost(&expanded) < cost(&staged) {
        expanded
    } else {
        staged
    }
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

fn is_unit_row(lf: &LoweredFilter, i: usize, row: &SparseRow) -> bool {
    row.len() == 1 && row[0].0 == i && lf.model.graph.is_one(row[0].1)
}

fn staged(
    lf: &mut LoweredFilter,
    f_rows: &[SparseRow],
    renormalize: Vec<Renormalize>,
) -> PredictFn {
    // Step 1: x⁺ and the compound entries of F, evaluated at the prior state.
    let (moved, mut roots, mut targets) = next_state_roots(lf);
    let mut f_local: Vec<SparseRow> = Vec::with_capacity(f_rows.len());
    for (i, row) in f_rows.iter().enumerate() {
        let mut local_row = Vec::with_capacity(row.len());
        for &(k, e) in row {
            let simple = matches!(lf.model.graph.node(e), Node::Const(_) | Node::Symbol(_));
            if simple {
                local_row.push((k, e));
            } else {
                let sym = lf.model.graph.symbol(&format!("F{i}_{k}"));
                roots.push(e);
                targets.push(Target::Local(symbol_id(lf, sym)));
                local_row.push((k, sym));
            }
        }
        f_local.push(local_row);
    }
    let mut steps = vec![Step {
        label: "x⁺ = f(x) and the non-constant entries of F",
        program: cse(&lf.model.graph, &roots),
        targets,
    }];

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
        }],
        moved_states: moved,
        renormalize,
    }
}

fn symbol_id(lf: &LoweredFilter, e: ExprId) -> SymbolId {
    lf.model.graph.symbol_id(e).expect("a fresh symbol")
}
