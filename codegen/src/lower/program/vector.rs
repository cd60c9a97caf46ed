//! One measurement's vector update. Fused (its rows share their `u` support, their
//! correction is not looped, no state inhibited): each row in a scope of its own computes
//! its gain against P less the earlier accepted rows' pending corrections
//! (`P⁽ʳ⁾ Hᵣᵀ = P Hᵣᵀ − Σₚ uₚ (kₚ·Hᵣ)`) and corrects the state; P is then corrected once,
//! in one pass, in column tiles so a tile's gains stay in registers. While states are
//! inhibited, each row does what its own function does then (the shared correction), in a
//! scope of its own. Otherwise the rows' own functions run one after the other. Rows that
//! correct an error-state quaternion reset P once, at the end, in every one of these forms
//! ([`super::deferred`]).

use super::deferred::{self, Blocks};
use super::inject;
use super::predict::{renormalize, store_state};
use super::row::stored_variance;
use super::row::{checks, correct_state, health, inhibited_scope, load_gate, measured};
use super::scope::{FnBuilder, Places};
use super::RankOneStyle;
use crate::ir::{BinOp, Cond, Cost, Exit, Function, FunctionKind, Local, LocalName, Operand};
use crate::ir::{Place, Reject, Stmt};
use crate::lower::{LoweredFilter, RowFn, VectorFn};

/// Columns per tile of the single pass (on a Cortex-M4F's 32 single registers: 8 columns
/// × 3 rows of k plus one row's u).
const TILE: usize = 8;

pub(super) fn build(
    lf: &LoweredFilter,
    places: &Places,
    v: &VectorFn,
    style: RankOneStyle,
) -> Function {
    let mut fb = FnBuilder::new(lf, places);
    let meas = &lf.spec.measurements[v.measurement];
    let rows: Vec<&RowFn> = v.rows.iter().map(|&k| &lf.rows[k]).collect();
    let touched = rows[0].rank_one.len();
    let fused = v.fused && !style.looped(touched);
    let blocks = Blocks::of(&rows);
    let doc = if fused {
        fb.open();
        match &blocks {
            Some(blocks) => deferred::rows(&mut fb, &rows, blocks, |_| true),
            None => {
                for (slot, r) in rows.iter().enumerate() {
                    let scope = inhibited_scope(&mut fb, slot, r);
                    fb.push(scope);
                }
            }
        }
        let inhibited = fb.close();
        fb.open();
        fused_body(&mut fb, &rows, blocks.as_ref());
        let body = fb.close();
        fb.push(Stmt::If {
            cond: Cond::Inhibiting,
            then: inhibited,
            otherwise: body,
        });
        format!(
            "Fuses the {} rows of `{}` in order, with the scalar-update semantics of calling \
             each row's function in turn: each row's gain is computed against P less the \
             earlier accepted rows' corrections, the state is corrected (and renormalised) row \
             by row, and P is corrected once, in one pass over the {touched} stored entries the \
             rows touch. Rows switched off in the row mask give `Reject::Disabled`; with states \
             inhibited, the rows run one after the other.",
            rows.len(),
            meas.name
        )
    } else {
        match &blocks {
            Some(blocks) => {
                deferred::rows(&mut fb, &rows, blocks, |r| style.looped(r.rank_one.len()));
            }
            None => {
                for (slot, r) in rows.iter().enumerate() {
                    fb.push(Stmt::CallRow { slot, row: r.index });
                }
            }
        }
        format!(
            "Fuses the {} rows of `{}` in order, one scalar update each (rows switched off in \
             the row mask give `Reject::Disabled`).",
            rows.len(),
            meas.name
        )
    };
    let doc = match blocks {
        Some(_) => format!(
            "{doc} The error-state reset of P is done once, after the last row, with the sum \
             of the accepted rows' δθ."
        ),
        None => doc,
    };
    let mut f = fb.finish(
        format!("update_{}", meas.name),
        FunctionKind::Vector {
            measurement: v.measurement,
            fused,
        },
        doc,
    );
    // A row that reads inputs makes its vector update take them too.
    f.reads_inputs |= rows.iter().any(|r| lf.row_reads_inputs(r));
    f
}

/// The gains of one fused row: `u` and `k` on the shared support, and its `δθ` when the
/// rows correct an error-state quaternion.
struct Gains {
    u: Vec<Local>,
    k: Vec<Local>,
    dtheta: Vec<Local>,
}

fn fused_body(fb: &mut FnBuilder<'_>, rows: &[&RowFn], blocks: Option<&Blocks>) {
    let support: Vec<usize> = rows[0].u.iter().map(|&(a, _)| a).collect();
    let mut gains: Vec<Gains> = Vec::with_capacity(rows.len());
    for (r, row) in rows.iter().enumerate() {
        let g = Gains {
            u: (0..support.len())
                .map(|p| fb.fresh(LocalName::Indexed2("gain_u", r, p)))
                .collect(),
            k: (0..support.len())
                .map(|p| fb.fresh(LocalName::Indexed2("gain_k", r, p)))
                .collect(),
            dtheta: blocks.map_or_else(Vec::new, |b| b.outputs(fb, r)),
        };
        fb.open();
        fused_row(fb, r, row, &support, &gains, blocks);
        let body = fb.close();
        let mut groups = vec![support.len(), support.len()];
        groups.extend(blocks.map_or_else(Vec::new, Blocks::groups));
        fb.push(Stmt::RowScope {
            slot: r,
            row: row.index,
            outputs: g.u.iter().chain(&g.k).chain(&g.dtheta).copied().collect(),
            groups,
            body,
        });
        gains.push(g);
    }
    single_pass(fb, rows[0], &gains);
    if let Some(blocks) = blocks {
        let outputs: Vec<&[Local]> = gains.iter().map(|g| g.dtheta.as_slice()).collect();
        deferred::finish(fb, blocks, &outputs);
    }
}

/// One row in its scope: checks, `u` less the pending corrections, state correction.
fn fused_row(
    fb: &mut FnBuilder<'_>,
    r: usize,
    row: &RowFn,
    support: &[usize],
    earlier: &[Gains],
    blocks: Option<&Blocks>,
) {
    let outputs = 2 * support.len() + blocks.map_or(0, Blocks::len);
    let zeros = vec![Operand::Const(0.0); outputs];
    fb.guard(
        Cond::RowDisabled(row.index),
        Exit::Reject(Reject::Disabled),
        zeros.clone(),
    );
    let y = measured(fb, r, row.measurement, &zeros);
    let gate = load_gate(fb, row.measurement);
    let mut no_state = vec![None; fb.lf.spec.state_len()];
    for step in &row.steps {
        fb.step(step, &mut no_state);
    }
    let mut u: Vec<Operand> = row.u.iter().map(|&(_, sym)| fb.symbol(sym)).collect();
    let mut s = fb.symbol(row.s);
    if r > 0 {
        for (p, g) in earlier.iter().enumerate() {
            let c = h_dot(fb, row, support, &g.k, None, LocalName::Indexed("c", p));
            for (pos, ua) in u.iter_mut().enumerate() {
                let term = fb.binary(
                    LocalName::Indexed2("pending", p, pos),
                    BinOp::Mul,
                    Operand::Local(g.u[pos]),
                    c,
                    Cost::Core,
                );
                let name = LocalName::Symbol(row.u[pos].1);
                *ua = fb.binary(name, BinOp::Sub, *ua, term, Cost::Core);
            }
        }
        let variance = fb.expr(fb.lf.variance_params[row.measurement][row.row]);
        let u_locals: Vec<Operand> = u.clone();
        s = h_dot_operands(
            fb,
            row,
            support,
            &u_locals,
            Some(variance),
            LocalName::Symbol(row.s),
        );
    }
    let h = fb.symbol(row.h);
    let acc = checks(fb, y, h, s, gate, &zeros);
    if fb.lf.spec.measurements[row.measurement].health {
        let mut pending =
            |fb: &mut FnBuilder<'_>, pos: usize, a: usize| pending_variance(fb, pos, a, earlier);
        health(fb, row, &u, acc.inv_s, &zeros, &mut pending);
    }
    let (mut state, dx) = correct_state(fb, row, &u, acc.nu_over_s);
    let halves = inject::unrolled(fb, row, &dx, &mut state);
    renormalize(fb, &row.renormalize, &mut state);
    store_state(fb, &state);
    let k: Vec<Operand> = u
        .iter()
        .enumerate()
        .map(|(pos, &ua)| {
            let name = LocalName::Indexed("k", support[pos]);
            fb.binary(name, BinOp::Mul, ua, acc.inv_s, Cost::Core)
        })
        .collect();
    fb.push(Stmt::Exit {
        exit: Exit::Accept {
            nu: acc.nu,
            s: acc.s,
        },
        values: u
            .into_iter()
            .chain(k)
            .chain(blocks.map_or_else(Vec::new, |b| b.values(row, &halves)))
            .collect(),
    });
}

/// `P_aa` less the earlier rows' pending corrections `Σₚ uₚ[a]·kₚ[a]`: the variance the
/// earlier rows leave, which the health check compares with (`pos`: `a` in the support).
fn pending_variance(
    fb: &mut FnBuilder<'_>,
    pos: usize,
    a: usize,
    earlier: &[Gains],
) -> Option<Operand> {
    let mut v = stored_variance(fb, a)?;
    for (p, g) in earlier.iter().enumerate() {
        let (u, k) = (Operand::Local(g.u[pos]), Operand::Local(g.k[pos]));
        let term = fb.binary(
            LocalName::Indexed2("pvk", p, a),
            BinOp::Mul,
            u,
            k,
            Cost::Check,
        );
        v = fb.binary(
            LocalName::Indexed2("pvar", p, a),
            BinOp::Sub,
            v,
            term,
            Cost::Check,
        );
    }
    Some(v)
}

/// `Σ Hᵣ[c]·v[c]` over this row's H entries on the support (a unit entry multiplies
/// nothing), plus `last` if given, summed left to right.
fn h_dot(
    fb: &mut FnBuilder<'_>,
    row: &RowFn,
    support: &[usize],
    v: &[Local],
    last: Option<Operand>,
    name: LocalName,
) -> Operand {
    let v: Vec<Operand> = v.iter().map(|&l| Operand::Local(l)).collect();
    h_dot_operands(fb, row, support, &v, last, name)
}

fn h_dot_operands(
    fb: &mut FnBuilder<'_>,
    row: &RowFn,
    support: &[usize],
    v: &[Operand],
    last: Option<Operand>,
    name: LocalName,
) -> Operand {
    let mut terms: Vec<Operand> = Vec::new();
    for (k, &(col, e)) in row.h_entries.iter().enumerate() {
        let Some(pos) = support.iter().position(|&a| a == col) else {
            continue;
        };
        if fb.lf.model.graph.is_one(e) {
            terms.push(v[pos]);
        } else {
            let h = fb.expr(e);
            let product = LocalName::Indexed2("hv", k, pos);
            terms.push(fb.binary(product, BinOp::Mul, h, v[pos], Cost::Core));
        }
    }
    terms.extend(last);
    let Some((&first, rest)) = terms.split_first() else {
        return Operand::Const(0.0);
    };
    let mut sum = first;
    for (k, &t) in rest.iter().enumerate() {
        let partial = if k + 1 == rest.len() {
            name.clone()
        } else {
            LocalName::Indexed2("partial", k, 0)
        };
        sum = fb.binary(partial, BinOp::Add, sum, t, Cost::Core);
    }
    sum
}

/// `P −= Σᵣ uᵣ kᵣᵀ` on the stored entries the rows touch, the rows' terms in order
/// (a rejected row's gains are zero), in column tiles.
fn single_pass(fb: &mut FnBuilder<'_>, first: &RowFn, gains: &[Gains]) {
    let mut entries = first.rank_one.clone();
    entries.sort_by_key(|&(slot, pa, pb)| (pb / TILE, pa, slot));
    for &(slot, pa, pb) in &entries {
        for g in gains {
            let term = fb.binary(
                LocalName::Indexed2("uk", pa, pb),
                BinOp::Mul,
                Operand::Local(g.u[pa]),
                Operand::Local(g.k[pb]),
                Cost::Core,
            );
            fb.push(Stmt::Update {
                place: Place::Cov(slot),
                op: BinOp::Sub,
                value: term,
            });
        }
    }
}
