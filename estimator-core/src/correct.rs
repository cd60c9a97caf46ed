//! The shared, looped forms of a row's correction: [`correct_masked`] (used with
//! inhibited states, and by rows generated in the looped, smaller-flash form) and
//! [`renormalize`]. They perform, entry by entry, the same operations in the same order as
//! the straight-line code a generated row writes, so both forms give the same bits.

use crate::mask::{bit, is_empty};
use crate::scalar::Scalar;

/// Where the packed covariance's entries are: `row[k] <= col[k]` for slot `k`, and, when
/// every stored row is a contiguous run of columns starting at the diagonal, the end
/// (exclusive) of each row's run, so the triangle is walked without index look-ups.
#[derive(Clone, Copy, Debug)]
pub struct Layout<'a> {
    pub row: &'a [usize],
    pub col: &'a [usize],
    pub row_end: Option<&'a [usize]>,
}

/// `x += m∘u·(ν/s)` (m: the states not inhibited), `k = u/s`, `P −= u kᵀ` on the stored
/// triangle except the inhibited × inhibited block, then [`renormalize`] on `blocks`.
/// `u` is `P Hᵀ` in full (one entry per state); `k` is scratch of the same length;
/// `inhibit` the words of the inhibited-state mask ([`crate::Mask::bits`]).
#[allow(clippy::too_many_arguments)]
pub fn correct_masked<S: Scalar>(
    x: &mut [S],
    p: &mut [S],
    layout: Layout<'_>,
    u: &[S],
    k: &mut [S],
    nu_over_s: S,
    inv_s: S,
    inhibit: &[u64],
    blocks: &[(usize, usize)],
) {
    for (i, (xi, &ui)) in x.iter_mut().zip(u).enumerate() {
        if !bit(inhibit, i) {
            *xi = *xi + ui * nu_over_s;
        }
    }
    for (ki, &ui) in k.iter_mut().zip(u) {
        *ki = ui * inv_s;
    }
    match layout.row_end {
        Some(row_end) if is_empty(inhibit) => subtract_contiguous(p, row_end, u, k),
        _ => subtract_masked(p, layout, u, k, inhibit),
    }
    renormalize(x, blocks);
}

/// `P −= u kᵀ` over a triangle stored row after row, each row a run from the diagonal.
fn subtract_contiguous<S: Scalar>(p: &mut [S], row_end: &[usize], u: &[S], k: &[S]) {
    let mut slots = p.iter_mut();
    for (i, (&ui, &end)) in u.iter().zip(row_end).enumerate() {
        for &kc in k.iter().take(end).skip(i) {
            if let Some(pk) = slots.next() {
                *pk = *pk - ui * kc;
            }
        }
    }
}

/// `P −= u kᵀ` slot by slot, skipping the inhibited × inhibited block.
fn subtract_masked<S: Scalar>(p: &mut [S], layout: Layout<'_>, u: &[S], k: &[S], inhibit: &[u64]) {
    for ((pk, &r), &c) in p.iter_mut().zip(layout.row).zip(layout.col) {
        if bit(inhibit, r) && bit(inhibit, c) {
            continue;
        }
        if let (Some(&ur), Some(&kc)) = (u.get(r), k.get(c)) {
            *pk = *pk - ur * kc;
        }
    }
}

/// `e ← e / √(Σ e²)` for each `(offset, len)` block of `x` (the sum from the first element
/// on; a zero or non-finite norm leaves the block as it is).
pub fn renormalize<S: Scalar>(x: &mut [S], blocks: &[(usize, usize)]) {
    for &(offset, len) in blocks {
        let Some(block) = x.get_mut(offset..offset.saturating_add(len)) else {
            continue;
        };
        let mut squares = block.iter().map(|&e| e * e);
        let Some(first) = squares.next() else {
            continue;
        };
        let norm = squares.fold(first, |acc, sq| acc + sq).sqrt();
        let inv = if norm > S::ZERO && norm.is_finite() {
            S::ONE / norm
        } else {
            S::ONE
        };
        for e in block.iter_mut() {
            *e = *e * inv;
        }
    }
}
