//! The covariance safeguards a spec asks for, appended to `predict`, in this order:
//!
//! 1. the prediction limit (`prediction_limit = …;`): `since += dt`; once `since` exceeds
//!    the limit, `since = 0`, `resets += 1`, and every state whose variance is outside
//!    `[0, initial variance]` (NaN included) has its row and column of P zeroed and its
//!    variance set to the initial one — what `estimator_core::safeguard::reset_uncertain`
//!    does, P block-diagonal between the reset states and the others, each block PSD.
//!    Every accepted row sets `since = 0` ([`mark_accepted`]);
//! 2. per element, the floor (`floor = …;`): `P_ii ← max(P_ii, floor)` (a NaN kept), so
//!    `P + D` with D diagonal ≥ 0;
//! 3. per element, the ceiling (`ceiling = …;`): a finite `P_ii` above it has its row and
//!    column scaled by `√(ceiling / P_ii)` and is set to the ceiling (`D P D`).
//!
//! Only after `predict`: a correction only lowers variances (so never passes a ceiling),
//! and the variances a correction leaves are checked by the next predict; PX4 EKF2 too
//! constrains its variances at the end of its covariance prediction (`predictCovariance`
//! calls `constrainStateVariances`; its ceiling fuses a zero innovation where this one
//! scales, `D P D`, both keeping P PSD).
//! Their arithmetic counts as checks ([`Cost::Check`]), the actions as taken (the
//! printed text's count). A spec without these keys gets none of these statements.

use super::scope::FnBuilder;
use crate::ir::{BinOp, Cond, Cost, Function, LocalName, Operand, ParamRef, Place, Rhs, Stmt};
use crate::lower::LoweredFilter;
use crate::sym::Func;
use estimator_spec::model::{Estimator, StateBlock};

/// A variance bound of a state block.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarianceBound {
    Floor,
    Ceiling,
}

impl VarianceBound {
    /// The spec key, and the prefix of the parameter field (`floor_<block>`).
    pub fn key(self) -> &'static str {
        match self {
            VarianceBound::Floor => "floor",
            VarianceBound::Ceiling => "ceiling",
        }
    }

    /// The parameter of state element `state`.
    pub fn param(self, state: usize) -> ParamRef {
        match self {
            VarianceBound::Floor => ParamRef::Floor { state },
            VarianceBound::Ceiling => ParamRef::Ceiling { state },
        }
    }
}

/// The per-state parameter fields of the safeguards, in the order every target lays them
/// out: for each block, its floor then its ceiling, each `(bound, block, defaults)`.
pub fn safeguard_fields(spec: &Estimator) -> Vec<(VarianceBound, &StateBlock, &[f64])> {
    let mut out = Vec::new();
    for s in &spec.states {
        if let Some(v) = &s.floor {
            out.push((VarianceBound::Floor, s, v.as_slice()));
        }
        if let Some(v) = &s.ceiling {
            out.push((VarianceBound::Ceiling, s, v.as_slice()));
        }
    }
    out
}

/// Whether `lf`'s spec asks for any safeguard.
pub(super) fn any(lf: &LoweredFilter) -> bool {
    let spec = &lf.spec;
    spec.process.prediction_limit.is_some()
        || spec
            .states
            .iter()
            .any(|s| s.floor.is_some() || s.ceiling.is_some())
}

/// The safeguards' statements, at the end of `predict`.
pub(super) fn predict_tail(fb: &mut FnBuilder<'_>) {
    if fb.lf.spec.process.prediction_limit.is_some() {
        prediction_limit(fb);
    }
    let lf = fb.lf;
    for block in &lf.spec.states {
        for k in 0..block.len() {
            let i = block.offset + k;
            let Some(slot) = lf.covariance.slot(i, i) else {
                continue;
            };
            let floor = block.floor.as_ref().map(|_| ParamRef::Floor { state: i });
            let ceiling = block
                .ceiling
                .as_ref()
                .map(|_| ParamRef::Ceiling { state: i });
            if floor.is_some() || ceiling.is_some() {
                bound_variance(fb, i, slot, floor, ceiling);
            }
        }
    }
}

fn check(fb: &mut FnBuilder<'_>, name: LocalName, rhs: Rhs) -> Operand {
    fb.let_(name, rhs, Cost::Check)
}

fn add(fb: &mut FnBuilder<'_>, name: &'static str, a: Operand, b: Operand) -> Operand {
    fb.binary(LocalName::Fixed(name), BinOp::Add, a, b, Cost::Check)
}

fn prediction_limit(fb: &mut FnBuilder<'_>) {
    let since = check(fb, LocalName::Fixed("since"), Rhs::Load(Place::Since));
    let dt = check(fb, LocalName::Fixed("dt_since"), Rhs::Load(Place::Dt));
    let since_new = add(fb, "since_new", since, dt);
    let limit = Rhs::Load(Place::Param(ParamRef::PredictionLimit));
    let limit = check(fb, LocalName::Fixed("limit"), limit);
    fb.open();
    store(fb, Place::Since, Operand::Const(0.0));
    let resets = check(fb, LocalName::Fixed("resets"), Rhs::Load(Place::Resets));
    let resets = add(fb, "resets_new", resets, Operand::Const(1.0));
    store(fb, Place::Resets, resets);
    let lf = fb.lf;
    let initial = lf.spec.initial_variance();
    for (i, &v0) in initial.iter().enumerate() {
        if let Some(slot) = lf.covariance.slot(i, i) {
            reset_if_uncertain(fb, i, slot, v0);
        }
    }
    let then = fb.close();
    let otherwise = vec![Stmt::Store {
        place: Place::Since,
        value: since_new,
    }];
    fb.push(Stmt::If {
        cond: Cond::Greater(since_new, limit),
        then,
        otherwise,
    });
}

/// `if !(0 ≤ P_ii ≤ v0) { row and column i of P zeroed, P_ii = v0 }`.
fn reset_if_uncertain(fb: &mut FnBuilder<'_>, i: usize, slot: usize, v0: f64) {
    let p = check(
        fb,
        LocalName::Indexed("p_reset", i),
        Rhs::Load(Place::Cov(slot)),
    );
    let mut then: Vec<Stmt> = row_slots(fb.lf, i)
        .into_iter()
        .map(|k| Stmt::Store {
            place: Place::Cov(k),
            value: Operand::Const(0.0),
        })
        .collect();
    then.push(Stmt::Store {
        place: Place::Cov(slot),
        value: Operand::Const(v0),
    });
    fb.push(Stmt::If {
        cond: Cond::NotWithin(p, Operand::Const(v0)),
        then,
        otherwise: Vec::new(),
    });
}

/// The floor then the ceiling of state `i`'s variance (packed slot `slot`).
fn bound_variance(
    fb: &mut FnBuilder<'_>,
    i: usize,
    slot: usize,
    floor: Option<ParamRef>,
    ceiling: Option<ParamRef>,
) {
    let mut p = check(
        fb,
        LocalName::Indexed("p_bound", i),
        Rhs::Load(Place::Cov(slot)),
    );
    if let Some(r) = floor {
        let f = check(
            fb,
            LocalName::Indexed("floor", i),
            Rhs::Load(Place::Param(r)),
        );
        let raised = Rhs::Select(Cond::Greater(f, p), f, p);
        p = check(fb, LocalName::Indexed("p_floored", i), raised);
        store(fb, Place::Cov(slot), p);
    }
    let Some(r) = ceiling else { return };
    let c = check(
        fb,
        LocalName::Indexed("ceiling", i),
        Rhs::Load(Place::Param(r)),
    );
    fb.open();
    let row = row_slots(fb.lf, i);
    if !row.is_empty() {
        let ratio = fb.binary(
            LocalName::Indexed("ratio", i),
            BinOp::Div,
            c,
            p,
            Cost::Check,
        );
        let scale = check(
            fb,
            LocalName::Indexed("scale", i),
            Rhs::Call(Func::Sqrt, ratio),
        );
        for k in row {
            let v = check(
                fb,
                LocalName::Indexed2("p_row", i, k),
                Rhs::Load(Place::Cov(k)),
            );
            let name = LocalName::Indexed2("p_scaled", i, k);
            let scaled = fb.binary(name, BinOp::Mul, v, scale, Cost::Check);
            store(fb, Place::Cov(k), scaled);
        }
    }
    store(fb, Place::Cov(slot), c);
    let scale_row = fb.close();
    // A variance above the ceiling and finite (then > 0): an infinite one is left to the
    // prediction limit, as `estimator_core::safeguard::clamp_variances` leaves it.
    let finite = Stmt::If {
        cond: Cond::PositiveFinite(p),
        then: scale_row,
        otherwise: Vec::new(),
    };
    fb.push(Stmt::If {
        cond: Cond::Greater(p, c),
        then: vec![finite],
        otherwise: Vec::new(),
    });
}

/// The packed slots of row and column `i` of P, its diagonal excluded.
fn row_slots(lf: &LoweredFilter, i: usize) -> Vec<usize> {
    let n = lf.spec.state_len();
    (0..n)
        .filter(|&j| j != i)
        .filter_map(|j| lf.covariance.slot(i, j))
        .collect()
}

fn store(fb: &mut FnBuilder<'_>, place: Place, value: Operand) {
    fb.push(Stmt::Store { place, value });
}

/// Before every accepted exit of `f` (a row function or a vector update), `since = 0`.
pub(super) fn mark_accepted(f: &mut Function) {
    mark_list(&mut f.body);
}

fn mark_list(list: &mut Vec<Stmt>) {
    let mut k = 0;
    while k < list.len() {
        for inner in nested_mut(&mut list[k]) {
            mark_list(inner);
        }
        if let Stmt::Exit {
            exit: crate::ir::Exit::Accept { .. },
            ..
        } = list[k]
        {
            let reset = Stmt::Store {
                place: Place::Since,
                value: Operand::Const(0.0),
            };
            list.insert(k, reset);
            k += 1;
        }
        k += 1;
    }
}

fn nested_mut(s: &mut Stmt) -> Vec<&mut Vec<Stmt>> {
    match s {
        Stmt::Block(b) | Stmt::RowScope { body: b, .. } => vec![b],
        Stmt::If {
            then, otherwise, ..
        } => vec![then, otherwise],
        _ => Vec::new(),
    }
}
