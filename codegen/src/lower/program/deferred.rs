//! The vector update of a measurement whose rows correct an error-state quaternion (see
//! [`crate::lower::error_state`]): the rows one after the other with the scalar-update
//! semantics, except that the covariance reset `P ← G P Gᵀ` is done once, after the last
//! row, with `G = I − [Δθ/2]×` of the sum `Δθ` of the accepted rows' `δθ` — to first order
//! the product of the rows' resets (`G(δθ₂) G(δθ₁) = G(δθ₁ + δθ₂) + O(|δθ|²)`, the order
//! the first-order reset itself neglects), at the cost of one reset instead of one per row.
//! Every later row's gain is computed against P as the earlier rows corrected it, not reset.
//! The nominal quaternion is still corrected (and renormalised) row by row.
//!
//! Each row's scope outputs its `δθ/2`, one triple per block ([`Blocks`]), zero when the
//! row is rejected or does not correct that block; [`finish`] sums them and resets P. The same
//! semantics hold fused or not, with states inhibited or not.

use super::inject;
use super::predict::{renormalize, store_state};
use super::row::{accept_with, correct_state, gain, rank_one};
use super::scope::FnBuilder;
use crate::ir::{BinOp, Cond, Cost, Exit, Local, LocalName, Operand, Reject, Stmt};
use crate::lower::{ErrorCorrection, RowFn};

/// The error-state blocks a vector update's rows correct, in offset order.
pub(super) struct Blocks {
    corrections: Vec<ErrorCorrection>,
}

impl Blocks {
    /// The blocks any of `rows` corrects (`None`: none, the update has no reset).
    pub(super) fn of(rows: &[&RowFn]) -> Option<Self> {
        let mut corrections: Vec<ErrorCorrection> = Vec::new();
        for c in rows.iter().flat_map(|r| &r.error_state) {
            if !corrections.iter().any(|d| d.offset == c.offset) {
                corrections.push(c.clone());
            }
        }
        corrections.sort_by_key(|c| c.offset);
        (!corrections.is_empty()).then_some(Blocks { corrections })
    }

    /// The number of scalar outputs a row scope gives (three per block).
    pub(super) fn len(&self) -> usize {
        3 * self.corrections.len()
    }

    /// Output groups of a row scope's `δθ/2` (one triple per block).
    pub(super) fn groups(&self) -> Vec<usize> {
        vec![3; self.corrections.len()]
    }

    /// Fresh locals for row slot `slot`'s `δθ/2` outputs.
    pub(super) fn outputs(&self, fb: &mut FnBuilder<'_>, slot: usize) -> Vec<Local> {
        (0..self.len())
            .map(|k| fb.fresh(LocalName::Indexed2("row_half_dtheta", slot, k)))
            .collect()
    }

    /// A row's `δθ/2` (one triple per block it corrects, in its order) as this update's
    /// outputs: zero for the blocks the row does not correct.
    pub(super) fn values(&self, row: &RowFn, halves: &[[Operand; 3]]) -> Vec<Operand> {
        let mut out = Vec::with_capacity(self.len());
        for c in &self.corrections {
            let k = row.error_state.iter().position(|d| d.offset == c.offset);
            out.extend(k.map_or([Operand::Const(0.0); 3], |k| halves[k]));
        }
        out
    }
}

/// The rows one after the other, each in a scope of its own ([`row_scope`];
/// `masked_only(row)`: the row corrects through the shared loop), then [`finish`].
pub(super) fn rows(
    fb: &mut FnBuilder<'_>,
    rows: &[&RowFn],
    blocks: &Blocks,
    masked_only: impl Fn(&RowFn) -> bool,
) {
    let mut outputs = Vec::with_capacity(rows.len());
    for (slot, r) in rows.iter().enumerate() {
        let (scope, out) = row_scope(fb, slot, r, blocks, masked_only(r));
        fb.push(scope);
        outputs.push(out);
    }
    let outputs: Vec<&[Local]> = outputs.iter().map(Vec::as_slice).collect();
    finish(fb, blocks, &outputs);
}

/// Row `row` as call slot `slot`: what its own function does (the shared correction
/// when `masked_only` — states known to be inhibited, or the looped form — otherwise the
/// unrolled correction unless states are inhibited), in a scope whose outputs are its
/// `δθ/2`, P not reset.
pub(super) fn row_scope(
    fb: &mut FnBuilder<'_>,
    slot: usize,
    row: &RowFn,
    blocks: &Blocks,
    masked_only: bool,
) -> (Stmt, Vec<Local>) {
    let outputs = blocks.outputs(fb, slot);
    let zeros = vec![Operand::Const(0.0); blocks.len()];
    fb.open();
    fb.guard(
        Cond::RowDisabled(row.index),
        Exit::Reject(Reject::Disabled),
        zeros.clone(),
    );
    let (acc, u) = gain(fb, slot, row, &zeros);
    fb.open();
    let halves = inject::masked(fb, row, &u, &acc);
    fb.push(accept_with(&acc, blocks.values(row, &halves)));
    let masked = fb.close();
    if masked_only {
        for stmt in masked {
            fb.push(stmt);
        }
    } else {
        fb.push(Stmt::If {
            cond: Cond::Inhibiting,
            then: masked,
            otherwise: Vec::new(),
        });
        let (mut state, dx) = correct_state(fb, row, &u, acc.nu_over_s);
        rank_one(fb, row, &u, acc.inv_s);
        let halves = inject::unrolled(fb, row, &dx, &mut state);
        renormalize(fb, &row.renormalize, &mut state);
        store_state(fb, &state);
        fb.push(accept_with(&acc, blocks.values(row, &halves)));
    }
    let body = fb.close();
    let scope = Stmt::RowScope {
        slot,
        row: row.index,
        outputs: outputs.clone(),
        groups: blocks.groups(),
        body,
    };
    (scope, outputs)
}

/// `Δθ/2 = Σᵣ δθᵣ/2` over the rows' outputs (in row order), then `P ← G P Gᵀ` per block.
pub(super) fn finish(fb: &mut FnBuilder<'_>, blocks: &Blocks, rows: &[&[Local]]) {
    let mut sums = Vec::with_capacity(blocks.corrections.len());
    for b in 0..blocks.corrections.len() {
        let theta = [0, 1, 2].map(|j| {
            let k = 3 * b + j;
            let mut sum = Operand::Local(rows[0][k]);
            for (r, out) in rows.iter().enumerate().skip(1) {
                let name = LocalName::Indexed2("sum_half_dtheta", r, k);
                sum = fb.binary(name, BinOp::Add, sum, Operand::Local(out[k]), Cost::Core);
            }
            sum
        });
        sums.push(theta);
    }
    inject::reset_all(fb, &blocks.corrections, &sums);
}
