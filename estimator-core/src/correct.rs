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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renormalize_scales_to_unit_norm_and_leaves_a_zero_block_alone() {
        let mut x = [3.0f64, 4.0, 0.0, 0.0, 7.0];
        // (0, 2): scaled by 1/5 (a product by the reciprocal, as the unrolled code does);
        // (2, 2): zero norm, left alone; (4, 9): past the end, ignored.
        renormalize(&mut x, &[(0, 2), (2, 2), (4, 9)]);
        let inv = 1.0 / 5.0;
        assert_eq!(x, [3.0 * inv, 4.0 * inv, 0.0, 0.0, 7.0]);
    }

    #[test]
    fn masked_correction_skips_inhibited_states_and_their_block() {
        // Two states, dense: slots (0,0), (0,1), (1,1).
        let layout = Layout {
            row: &[0, 0, 1],
            col: &[0, 1, 1],
            row_end: Some(&[2, 2]),
        };
        let (u, nu_over_s, inv_s) = ([2.0f64, 1.0], 0.5, 0.25);
        let mut k = [0.0; 2];
        let mut x = [10.0, 20.0];
        let mut p = [4.0, 1.0, 3.0];
        correct_masked(
            &mut x,
            &mut p,
            layout,
            &u,
            &mut k,
            nu_over_s,
            inv_s,
            &[0],
            &[],
        );
        // x += u ν/s; P −= u uᵀ/s.
        assert_eq!((x, p), ([11.0, 20.5], [3.0, 0.5, 2.75]));
        let (mut x, mut p) = ([10.0, 20.0], [4.0, 1.0, 3.0]);
        correct_masked(
            &mut x,
            &mut p,
            layout,
            &u,
            &mut k,
            nu_over_s,
            inv_s,
            &[0b10],
            &[],
        );
        // State 1 frozen: its value and P[1][1] stay, the cross term is corrected.
        assert_eq!((x, p), ([11.0, 20.0], [3.0, 0.5, 3.0]));
    }
}
