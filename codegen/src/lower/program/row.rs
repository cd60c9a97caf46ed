//! One scalar row's update: reject a non-finite measurement, compute `h`, the non-constant
//! H entries, `u = P Hᵀ` and `s`, reject a non-positive `s` or a gated innovation, then
//! correct the state and the covariance — straight-line on the entries the row touches,
//! or through the shared loop (looped rows, and every row while states are inhibited).

use super::inject;
use super::predict::{renormalize, store_state};
use super::scope::{FnBuilder, Places};
use super::RankOneStyle;
use crate::ir::{BinOp, Cond, Cost, Exit, Function, FunctionKind, LocalName, Operand};
use crate::ir::{ParamRef, Place, Reject, Rhs, Stmt};
use crate::lower::{LoweredFilter, RowFn};

/// What the checks leave for the correction.
pub(super) struct Accepted {
    pub nu: Operand,
    pub s: Operand,
    pub inv_s: Operand,
    pub nu_over_s: Operand,
}

pub(super) fn build(
    lf: &LoweredFilter,
    places: &Places,
    row: &RowFn,
    style: RankOneStyle,
) -> Function {
    let mut fb = FnBuilder::new(lf, places);
    let (acc, u) = gain(&mut fb, 0, row, &[]);
    let looped = style.looped(row.rank_one.len());
    let accept = accept(&acc);
    if looped {
        shared_correction(&mut fb, row, &u, &acc);
    } else {
        fb.open();
        shared_correction(&mut fb, row, &u, &acc);
        fb.push(accept.clone());
        let then = fb.close();
        fb.push(Stmt::If {
            cond: Cond::Inhibiting,
            then,
            otherwise: Vec::new(),
        });
        let (mut state, dx) = correct_state(&mut fb, row, &u, acc.nu_over_s);
        rank_one(&mut fb, row, &u, acc.inv_s);
        let halves = inject::unrolled(&mut fb, row, &dx, &mut state);
        inject::reset_all(&mut fb, &row.error_state, &halves);
        renormalize(&mut fb, &row.renormalize, &mut state);
        store_state(&mut fb, &state);
    }
    fb.push(accept);
    let meas = &lf.spec.measurements[row.measurement];
    let doc = format!(
        "Fuses row `{}` of `{}`: H has {} non-zero entries, u = P Hᵀ {}, the rank-one \
         correction touches {} stored entries{}.",
        if meas.rows[row.row].is_empty() {
            "-"
        } else {
            &meas.rows[row.row]
        },
        meas.name,
        row.h_support.len(),
        row.u.len(),
        row.rank_one.len(),
        if looped {
            " (through the shared loop)"
        } else {
            ""
        }
    );
    let name = format!("update_{}", row.name);
    fb.finish(name, FunctionKind::Row(row.index), doc)
}

/// Measured value `slot` of the call, `h`, the H entries, `u = P Hᵀ` and `s`, and the
/// checks (rejects exit with `reject_values`).
pub(super) fn gain(
    fb: &mut FnBuilder<'_>,
    slot: usize,
    row: &RowFn,
    reject_values: &[Operand],
) -> (Accepted, Vec<Operand>) {
    let y = measured(fb, slot, row.measurement, reject_values);
    let gate = load_gate(fb, row.measurement);
    let mut no_state = vec![None; fb.lf.spec.state_len()];
    for step in &row.steps {
        fb.step(step, &mut no_state);
    }
    let h = fb.symbol(row.h);
    let s = fb.symbol(row.s);
    let acc = checks(fb, y, h, s, gate, reject_values);
    let u: Vec<Operand> = row.u.iter().map(|&(_, sym)| fb.symbol(sym)).collect();
    if fb.lf.spec.measurements[row.measurement].health {
        let mut stored = |fb: &mut FnBuilder<'_>, _: usize, a: usize| stored_variance(fb, a);
        health(fb, row, &u, acc.inv_s, reject_values, &mut stored);
    }
    (acc, u)
}

/// `P_aa` as stored (`None`: not stored).
pub(super) fn stored_variance(fb: &mut FnBuilder<'_>, a: usize) -> Option<Operand> {
    let slot = fb.lf.covariance.slot(a, a)?;
    let p = fb.lf.model.graph.symbol_id(fb.lf.cov_symbols[slot])?;
    Some(fb.symbol(p))
}

/// The health check: exits with [`Reject::NegativeVariance`] (and `reject_values`) when
/// `u_a²·(1/s) > P_aa` for some state `a` of the row's `u` (the correction would make that
/// variance negative), `P_aa` as `variance` gives it (the stored one, or in a fused vector
/// update the one the earlier rows' pending corrections leave; `variance(fb, pos, a)`, `pos`
/// the position of `a` in the row's `u`).
pub(super) fn health(
    fb: &mut FnBuilder<'_>,
    row: &RowFn,
    u: &[Operand],
    inv_s: Operand,
    reject_values: &[Operand],
    variance: &mut dyn FnMut(&mut FnBuilder<'_>, usize, usize) -> Option<Operand>,
) {
    for (pos, (&ua, &(a, _))) in u.iter().zip(&row.u).enumerate() {
        let Some(paa) = variance(fb, pos, a) else {
            continue;
        };
        let sq = fb.binary(LocalName::Indexed("uu", a), BinOp::Mul, ua, ua, Cost::Check);
        let drop = fb.binary(
            LocalName::Indexed("drop", a),
            BinOp::Mul,
            sq,
            inv_s,
            Cost::Check,
        );
        fb.guard(
            Cond::Greater(drop, paa),
            Exit::Reject(Reject::NegativeVariance),
            reject_values.to_vec(),
        );
    }
}

pub(super) fn accept(acc: &Accepted) -> Stmt {
    accept_with(acc, Vec::new())
}

/// Accepted, binding the enclosing row scope's outputs to `values`.
pub(super) fn accept_with(acc: &Accepted, values: Vec<Operand>) -> Stmt {
    Stmt::Exit {
        exit: Exit::Accept {
            nu: acc.nu,
            s: acc.s,
        },
        values,
    }
}

/// Row `row` as call slot `slot` of a vector update while states are inhibited: what its
/// own function does then (the shared correction), in a scope of the caller — the
/// caller knows states are inhibited, so the row's unrolled correction is not there.
pub(super) fn inhibited_scope(fb: &mut FnBuilder<'_>, slot: usize, row: &RowFn) -> Stmt {
    fb.open();
    fb.guard(
        Cond::RowDisabled(row.index),
        Exit::Reject(Reject::Disabled),
        Vec::new(),
    );
    let (acc, u) = gain(fb, slot, row, &[]);
    shared_correction(fb, row, &u, &acc);
    fb.push(accept(&acc));
    Stmt::RowScope {
        slot,
        row: row.index,
        outputs: Vec::new(),
        groups: Vec::new(),
        body: fb.close(),
    }
}

/// The measured value `k` of the call for a row of `measurement`; a non-finite one, or
/// one outside the measurement's plausibility bound, exits with `reject_values`.
pub(super) fn measured(
    fb: &mut FnBuilder<'_>,
    k: usize,
    measurement: usize,
    reject_values: &[Operand],
) -> Operand {
    let y = fb.let_(
        LocalName::Indexed("y", k),
        Rhs::Load(Place::Measured(k)),
        Cost::Core,
    );
    fb.guard(
        Cond::NotFinite(y),
        Exit::Reject(Reject::NonFiniteMeasurement),
        reject_values.to_vec(),
    );
    let bound = fb.let_(
        LocalName::Fixed("bound"),
        Rhs::Load(Place::Param(ParamRef::Bound { measurement })),
        Cost::Core,
    );
    fb.guard(
        Cond::Outside(y, bound),
        Exit::Reject(Reject::OutOfRange),
        reject_values.to_vec(),
    );
    y
}

pub(super) fn load_gate(fb: &mut FnBuilder<'_>, measurement: usize) -> Operand {
    fb.let_(
        LocalName::Fixed("gate"),
        Rhs::Load(Place::Param(ParamRef::Gate { measurement })),
        Cost::Core,
    )
}

/// `ν = y − h`; exits when `s` is not positive and finite or `ν² > γ·s`; `1/s`, `ν/s`.
pub(super) fn checks(
    fb: &mut FnBuilder<'_>,
    y: Operand,
    h: Operand,
    s: Operand,
    gate: Operand,
    reject_values: &[Operand],
) -> Accepted {
    let nu = fb.binary(LocalName::Fixed("nu"), BinOp::Sub, y, h, Cost::Core);
    fb.guard(
        Cond::NotPositiveFinite(s),
        Exit::Reject(Reject::NonPositiveVariance),
        reject_values.to_vec(),
    );
    let nu2 = fb.binary(LocalName::Fixed("nu2"), BinOp::Mul, nu, nu, Cost::Check);
    let bound = fb.binary(LocalName::Fixed("gate_s"), BinOp::Mul, gate, s, Cost::Check);
    fb.guard(
        Cond::Greater(nu2, bound),
        Exit::Reject(Reject::Gate),
        reject_values.to_vec(),
    );
    let one = Operand::Const(1.0);
    let inv_s = fb.binary(LocalName::Fixed("inv_s"), BinOp::Div, one, s, Cost::Core);
    let nu_over_s = fb.binary(
        LocalName::Fixed("nu_over_s"),
        BinOp::Mul,
        nu,
        inv_s,
        Cost::Core,
    );
    Accepted {
        nu,
        s,
        inv_s,
        nu_over_s,
    }
}

/// The shared correction (with an error-state quaternion's own correction after it).
fn shared_correction(fb: &mut FnBuilder<'_>, row: &RowFn, u: &[Operand], acc: &Accepted) {
    if row.error_state.is_empty() {
        let stmt = masked(fb.lf, row, u, acc);
        fb.push(stmt);
    } else {
        let halves = inject::masked(fb, row, u, acc);
        inject::reset_all(fb, &row.error_state, &halves);
    }
}

/// `x_a += u_a·(ν/s)` on the support of `u` (an error-state quaternion's `δθ` indices
/// only get their `u_a·(ν/s)`); the new values and the steps, per state.
pub(super) fn correct_state(
    fb: &mut FnBuilder<'_>,
    row: &RowFn,
    u: &[Operand],
    nu_over_s: Operand,
) -> (Vec<Option<Operand>>, Vec<Option<Operand>>) {
    let mut state = vec![None; fb.lf.spec.state_len()];
    let mut dx = vec![None; fb.lf.spec.state_len()];
    for (&ua, &(a, _)) in u.iter().zip(&row.u) {
        let theta = inject::is_theta(row, a);
        let x = (!theta).then(|| fb.state(a));
        let step = fb.binary(
            LocalName::Indexed("dx", a),
            BinOp::Mul,
            ua,
            nu_over_s,
            Cost::Core,
        );
        dx[a] = Some(step);
        if let Some(x) = x {
            state[a] = Some(fb.binary(LocalName::NewState(a), BinOp::Add, x, step, Cost::Core));
        }
    }
    (state, dx)
}

/// `k = u/s`, then `P −= u kᵀ` in place on the stored entries the row touches.
pub(super) fn rank_one(fb: &mut FnBuilder<'_>, row: &RowFn, u: &[Operand], inv_s: Operand) {
    let k: Vec<Operand> = u
        .iter()
        .zip(&row.u)
        .map(|(&ua, &(a, _))| {
            fb.binary(
                LocalName::Indexed("k", a),
                BinOp::Mul,
                ua,
                inv_s,
                Cost::Core,
            )
        })
        .collect();
    for &(slot, pa, pb) in &row.rank_one {
        let term = fb.binary(
            LocalName::Indexed2("uk", pa, pb),
            BinOp::Mul,
            u[pa],
            k[pb],
            Cost::Core,
        );
        fb.push(Stmt::Update {
            place: Place::Cov(slot),
            op: BinOp::Sub,
            value: term,
        });
    }
}

/// The shared correction with this row's `u` over every state.
pub(super) fn masked(lf: &LoweredFilter, row: &RowFn, u: &[Operand], acc: &Accepted) -> Stmt {
    let mut full = vec![Operand::Const(0.0); lf.spec.state_len()];
    for (&ua, &(a, _)) in u.iter().zip(&row.u) {
        full[a] = ua;
    }
    Stmt::MaskedCorrection {
        u: full,
        nu_over_s: acc.nu_over_s,
        inv_s: acc.inv_s,
    }
}
