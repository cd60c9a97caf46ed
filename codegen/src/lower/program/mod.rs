//! The last lowering stage: the filter's programs become the [`FilterIr`] — every
//! statement of every function, with the choices a target should not make itself: the
//! form of each row's rank-one correction ([`RankOneStyle`]), the layout walk of the
//! shared correction, the order of the fused vector update's single pass over P.
//!
//! - `predict`: `x ← f(x)`, `P ← F P Fᵀ + Qd` step by step, renormalisation, stores;
//! - `row`: one scalar row: guards, `h`, `u = P Hᵀ`, `s`, gate, gain, corrections;
//! - `vector`: one measurement's rows, fused (one pass over P) or one after the other;
//! - `scope`: the function builder shared by the three.

mod deferred;
mod inject;
mod predict;
mod row;
mod scope;
mod vector;

pub(crate) use scope::used_symbols;

use crate::ir::{FilterIr, MeasurementEntry};
use crate::lower::LoweredFilter;

/// Unrolled straight-line code, or one shared loop over the stored triangle (smaller
/// flash, same arithmetic on the entries it touches).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RankOneStyle {
    Unrolled,
    Looped,
    /// Unrolled when a row touches at most this many stored entries, looped above.
    Auto(usize),
}

impl RankOneStyle {
    /// The default: unrolled up to the 19-state tracking filter's 190 entries.
    pub const DEFAULT: RankOneStyle = RankOneStyle::Auto(256);

    /// Whether a row touching `touched` stored entries is corrected by the shared loop.
    pub fn looped(self, touched: usize) -> bool {
        match self {
            RankOneStyle::Unrolled => false,
            RankOneStyle::Looped => true,
            RankOneStyle::Auto(limit) => touched > limit,
        }
    }
}

impl Default for RankOneStyle {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Builds the IR of every function of `lf`.
pub fn build(lf: &LoweredFilter, style: RankOneStyle) -> FilterIr {
    let places = scope::Places::new(lf);
    let predict = predict::build(lf, &places);
    let rows = lf
        .rows
        .iter()
        .map(|r| row::build(lf, &places, r, style))
        .collect();
    let mut vectors = Vec::new();
    let measurements = lf
        .spec
        .measurements
        .iter()
        .enumerate()
        .map(|(m, meas)| {
            let first_row = lf.rows.iter().position(|r| r.measurement == m).unwrap_or(0);
            let count = lf.rows.iter().filter(|r| r.measurement == m).count();
            let vector = lf.vectors.iter().find(|v| v.measurement == m).map(|v| {
                vectors.push(vector::build(lf, &places, v, style));
                vectors.len() - 1
            });
            MeasurementEntry {
                name: meas.name.clone(),
                first_row,
                rows: count,
                vector,
            }
        })
        .collect();
    FilterIr {
        predict,
        rows,
        vectors,
        measurements,
        renormalize: lf
            .spec
            .states
            .iter()
            .filter(|s| s.renormalize)
            .map(|s| (s.offset, s.len()))
            .collect(),
        stored: lf.covariance.stored(),
        row_end: contiguous_row_ends(lf),
    }
}

/// When every stored row of P is one run of columns from the diagonal, laid out row after
/// row (dense blocks stored contiguously): the end of each row's run (an index with no
/// covariance, an error-state quaternion's `q_0`, an empty run: its own index).
fn contiguous_row_ends(lf: &LoweredFilter) -> Option<Vec<usize>> {
    let n = lf.spec.state_len();
    let mut row_end = vec![0usize; n];
    for &o in &lf.error_blocks {
        row_end[o] = o;
    }
    let mut expected = 0usize;
    for &(i, j) in &lf.covariance.entries {
        let next = if row_end[i] == 0 { i } else { expected + 1 };
        if j != next {
            return None;
        }
        expected = j;
        row_end[i] = j + 1;
    }
    (0..n)
        .all(|i| row_end[i] > i || lf.error_blocks.contains(&i))
        .then_some(row_end)
}
