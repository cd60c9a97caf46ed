//! `predict`: the lowered steps in order (covariance entries stored as they are
//! computed), the renormalisation of every quaternion block the prediction moved, and the
//! new state stored.

use super::scope::{used_symbols, FnBuilder, Places};
use crate::ir::{BinOp, Cond, Cost, Function, FunctionKind, LocalName, Operand, Place, Rhs, Stmt};
use crate::lower::{LoweredFilter, Renormalize};
use crate::sym::Func;

pub(super) fn build(lf: &LoweredFilter, places: &Places) -> Function {
    let pred = &lf.predict;
    let mut fb = FnBuilder::new(lf, places);
    // Steps that do not reload the covariance read it as it was when predict started.
    let up_front = used_symbols(pred.steps.iter().filter(|s| !s.load_cov));
    let mut used = used_symbols(&pred.steps);
    used.retain(|s| !matches!(places.get(*s), Some(Place::Cov(_))) || up_front.contains(s));
    fb.preload(&used);
    let mut new_state = vec![None; lf.spec.state_len()];
    for step in &pred.steps {
        fb.step(step, &mut new_state);
    }
    let moved: Vec<Renormalize> = pred
        .renormalize
        .iter()
        .copied()
        .filter(|b| (b.offset..b.offset + b.len).any(|i| new_state[i].is_some()))
        .collect();
    renormalize(&mut fb, &moved, &mut new_state);
    store_state(&mut fb, &new_state);
    super::safeguard::predict_tail(&mut fb);
    let doc = format!(
        "Prediction over one period: x ← f(x), P ← F P Fᵀ + Qd on the {} stored entries{}{}.",
        lf.covariance.stored(),
        if pred.renormalize.is_empty() {
            ""
        } else {
            ", then quaternion renormalisation"
        },
        if super::safeguard::any(lf) {
            ", then the covariance safeguards (prediction limit, variance floors and ceilings)"
        } else {
            ""
        }
    );
    fb.finish("predict".to_owned(), FunctionKind::Predict, doc)
}

/// `e ← e / √(Σ e²)` on each block, from the values in `state` (the current state where
/// `None`); the unit values replace them. The sum runs from the first element on, as
/// [`estimator_core::correct::renormalize`] does; a zero or non-finite norm scales by 1.
pub(super) fn renormalize(
    fb: &mut FnBuilder<'_>,
    blocks: &[Renormalize],
    state: &mut [Option<Operand>],
) {
    for b in blocks {
        let values: Vec<Operand> = (b.offset..b.offset + b.len)
            .map(|i| state[i].unwrap_or_else(|| fb.state(i)))
            .collect();
        let mut sum: Option<Operand> = None;
        for (k, &v) in values.iter().enumerate() {
            let name = LocalName::Indexed2("sq", b.offset, k);
            let square = fb.binary(name, BinOp::Mul, v, v, Cost::Renormalize);
            sum = Some(match sum {
                None => square,
                Some(acc) => {
                    let name = LocalName::Indexed2("sum_sq", b.offset, k);
                    fb.binary(name, BinOp::Add, acc, square, Cost::Renormalize)
                }
            });
        }
        let Some(sum) = sum else { continue };
        let norm = fb.let_(
            LocalName::Indexed("norm", b.offset),
            Rhs::Call(Func::Sqrt, sum),
            Cost::Renormalize,
        );
        let one = Operand::Const(1.0);
        let recip = fb.binary(
            LocalName::Indexed("recip_norm", b.offset),
            BinOp::Div,
            one,
            norm,
            Cost::Renormalize,
        );
        let inv = fb.let_(
            LocalName::Indexed("inv_norm", b.offset),
            Rhs::Select(Cond::PositiveFinite(norm), recip, one),
            Cost::Renormalize,
        );
        for (k, &v) in values.iter().enumerate() {
            let i = b.offset + k;
            state[i] = Some(fb.binary(LocalName::Unit(i), BinOp::Mul, v, inv, Cost::Renormalize));
        }
    }
}

/// Stores every new state value.
pub(super) fn store_state(fb: &mut FnBuilder<'_>, state: &[Option<Operand>]) {
    for (i, v) in state.iter().enumerate() {
        if let Some(value) = *v {
            fb.push(Stmt::Store {
                place: Place::State(i),
                value,
            });
        }
    }
}
