//! Lowering of one scalar measurement row: `h(x)`, the non-zero entries of `H`,
//! `u = P Hᵀ` over the stored entries only, `s = H u + r`. The gain, state correction and
//! rank-one covariance correction that follow are structured (see [`super::RowFn`]): they
//! touch only the entries of `u` that are non-zero and the stored entries of P they meet.

use super::{ErrorCorrection, LoweredFilter, Renormalize, RowFn, Step, Target};
use crate::elaborate::SparseRow;
use crate::sym::{cse, ExprId, Node, SymbolId};

pub(super) fn lower(
    lf: &mut LoweredFilter,
    m: usize,
    r: usize,
    index: usize,
    h_row: &SparseRow,
    renormalize: Vec<Renormalize>,
) -> RowFn {
    let meas = &lf.spec.measurements[m];
    let row_name = &meas.rows[r];
    let name = if row_name.is_empty() {
        meas.name.clone()
    } else {
        format!("{}_{}", meas.name, row_name)
    };
    let n = lf.spec.state_len();

    // Step 1: h and the compound entries of H.
    let h_expr = lf.model.measurements[m][r];
    let h_sym = lf.model.graph.symbol("h");
    let mut roots = vec![h_expr];
    let mut targets = vec![Target::Local(symbol_id(lf, h_sym))];
    let mut h_local = Vec::with_capacity(h_row.len());
    for &(k, e) in h_row {
        if matches!(lf.model.graph.node(e), Node::Const(_) | Node::Symbol(_)) {
            h_local.push((k, e));
        } else {
            let sym = lf.model.graph.symbol(&format!("H{k}"));
            roots.push(e);
            targets.push(Target::Local(symbol_id(lf, sym)));
            h_local.push((k, sym));
        }
    }
    let mut steps = vec![Step {
        label: "h(x) and the non-constant entries of H",
        program: cse(&lf.model.graph, &roots),
        targets,
        load_cov: false,
    }];

    // Step 2: u = P Hᵀ where non-zero, then s = H u + r.
    let mut roots = Vec::new();
    let mut targets = Vec::new();
    let mut u = Vec::new();
    let mut u_value = vec![None; n];
    for (a, value) in u_value.iter_mut().enumerate() {
        let met: Vec<(usize, ExprId)> = h_local
            .iter()
            .copied()
            .filter(|&(k, _)| lf.covariance.slot(a, k).is_some())
            .collect();
        let terms: Vec<ExprId> = met
            .into_iter()
            .map(|(k, h)| {
                let p = lf.cov(a, k);
                lf.model.graph.mul(p, h)
            })
            .collect();
        if terms.is_empty() {
            continue;
        }
        let e = lf.model.graph.sum(&terms);
        if lf.model.graph.is_zero(e) {
            continue;
        }
        let sym = lf.model.graph.symbol(&format!("u{a}"));
        roots.push(e);
        targets.push(Target::Local(symbol_id(lf, sym)));
        u.push((a, symbol_id(lf, sym)));
        *value = Some(sym);
    }
    steps.push(Step {
        label: "u = P Hᵀ (non-zero entries)",
        program: cse(&lf.model.graph, &roots),
        targets,
        load_cov: false,
    });
    let mut terms: Vec<ExprId> = h_local
        .iter()
        .filter_map(|&(k, h)| u_value[k].map(|uk| lf.model.graph.mul(h, uk)))
        .collect();
    terms.push(lf.variance_params[m][r]);
    let s_expr = lf.model.graph.sum(&terms);
    let s_sym = lf.model.graph.symbol("s");
    steps.push(Step {
        label: "s = H u + r",
        program: cse(&lf.model.graph, &[s_expr]),
        targets: vec![Target::Local(symbol_id(lf, s_sym))],
        load_cov: false,
    });

    // The rank-one correction: every stored entry of nz(u) × nz(u).
    let mut rank_one = Vec::new();
    for (pa, &(a, _)) in u.iter().enumerate() {
        for (pb, &(b, _)) in u.iter().enumerate().skip(pa) {
            if let Some(slot) = lf.covariance.slot(a, b) {
                rank_one.push((slot, pa, pb));
            }
        }
    }
    rank_one.sort_unstable();
    let error_state = lf
        .error_blocks
        .clone()
        .into_iter()
        .filter(|&o| u.iter().any(|&(a, _)| a > o && a < o + 4))
        .map(|o| {
            let half = super::error_state::half_theta_symbols(&mut lf.model.graph, o);
            let reset = super::error_state::reset_step(lf, o, half);
            ErrorCorrection {
                offset: o,
                half_theta: half.map(|t| symbol_id(lf, t)),
                reset,
            }
        })
        .collect();
    let renormalize = renormalize
        .into_iter()
        .filter(|b| {
            u.iter()
                .any(|&(a, _)| a >= b.offset && a < b.offset + b.len)
        })
        .collect();
    RowFn {
        name,
        measurement: m,
        row: r,
        index,
        steps,
        h: symbol_id(lf, h_sym),
        s: symbol_id(lf, s_sym),
        u,
        rank_one,
        h_support: h_row.iter().map(|&(k, _)| k).collect(),
        h_entries: h_local,
        renormalize,
        error_state,
    }
}

fn symbol_id(lf: &LoweredFilter, e: ExprId) -> SymbolId {
    lf.model.graph.symbol_id(e).expect("a fresh symbol")
}
