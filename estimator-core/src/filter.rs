//! [`Filter`]: any filter — a generated module's `Filter` or the IR interpreter — seen
//! through slices, indices and names, so run loops, tests and tools are written once.
//! Object-safe: `&mut dyn Filter<Scalar = f64>` is how the runtime holds one.

use crate::outcome::{Innovation, Reject};

/// A named contiguous range of a flat vector: a state block (`q`: offset 6, len 4), a
/// measurement (its first row and number of rows), an input.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Span<'a> {
    pub name: &'a str,
    pub offset: usize,
    pub len: usize,
}

/// The result of one row update.
pub type RowResult<S> = Result<Innovation<S>, Reject>;

/// A filter by names and indices. Indices: states in state-vector order, rows in row
/// order (measurement after measurement), measurements in spec order. Out-of-range
/// indices and unknown names never panic: they read as absent and change nothing.
///
/// ```
/// use estimator_core::Filter;
///
/// estimator_macros::estimator! {
///     estimator cart;
///     period dt = 0.01;
///     state p: scalar { init_var = 1.0; }
///     state v: scalar { noise density = 0.1; }
///     process { p = p + dt * v; }
///     measurement pos: scalar { model = p; variance = 0.01; }
/// }
///
/// /// A tool written once for any filter: fuse `y` on the row named `row`.
/// fn fuse_named(filter: &mut dyn Filter<Scalar = f64>, row: &str, y: f64) -> bool {
///     let found = (0..).map_while(|r| filter.row_name(r).map(|n| (r, n == row)));
///     match found.filter(|&(_, hit)| hit).map(|(r, _)| r).next() {
///         Some(r) => filter.update_row(r, y, &[]).is_ok(),
///         None => false,
///     }
/// }
///
/// let mut filter = cart::Filter::new();
/// filter.predict(0.01, &cart::Inputs::default());
/// assert!(fuse_named(&mut filter, "pos", 0.3));
/// assert!(!fuse_named(&mut filter, "speed", 1.0)); // unknown: nothing fused, no panic
/// assert_eq!(Filter::state_name(&filter, 1), Some("v"));
/// assert!(Filter::state(&filter)[0] > 0.0);
/// ```
pub trait Filter {
    type Scalar: crate::Scalar;

    /// The spec's estimator name.
    fn name(&self) -> &str;
    /// State element `i`'s name (`q_0`, `b_g_2`, …).
    fn state_name(&self, i: usize) -> Option<&str>;
    /// Scalar measurement row `r`'s name (`accel_y`).
    fn row_name(&self, r: usize) -> Option<&str>;
    /// State block `k` (in state order), `None` past the last.
    fn block(&self, k: usize) -> Option<Span<'_>>;
    /// Measurement `m` with its first row and number of rows, `None` past the last.
    fn measurement(&self, m: usize) -> Option<Span<'_>>;
    /// Input `k` with its offset in the flat input vector, `None` past the last.
    fn input(&self, k: usize) -> Option<Span<'_>>;
    /// The length of the flat input vector.
    fn input_len(&self) -> usize;
    /// The quaternion blocks `(first element, length)`, renormalised after every
    /// prediction and correction.
    fn quaternion_blocks(&self) -> &[(usize, usize)];

    fn state(&self) -> &[Self::Scalar];
    fn state_mut(&mut self) -> &mut [Self::Scalar];
    /// The packed covariance (the stored upper-triangle entries, slot by slot).
    fn covariance(&self) -> &[Self::Scalar];
    fn covariance_mut(&mut self) -> &mut [Self::Scalar];
    /// The packed slot of entry (i, j), either order; `None` where structurally zero.
    fn covariance_slot(&self, i: usize, j: usize) -> Option<usize>;

    /// Runtime parameter field `k`'s name: spec parameters, `q_<block>` (process noise),
    /// `r_<measurement>` (noise variance per row), `gate_<measurement>`.
    fn param_name(&self, k: usize) -> Option<&str>;
    /// A parameter field by name, row-major.
    fn param(&self, name: &str) -> Option<&[Self::Scalar]>;
    fn param_mut(&mut self, name: &str) -> Option<&mut [Self::Scalar]>;

    /// `x ← f(x)`, `P ← F P Fᵀ + Qd` over `dt` with the flat inputs (missing ones zero).
    fn predict(&mut self, dt: Self::Scalar, inputs: &[Self::Scalar]);
    /// Fuses row `row` (rejected as [`Reject::Disabled`] when switched off or unknown).
    fn update_row(
        &mut self,
        row: usize,
        y: Self::Scalar,
        inputs: &[Self::Scalar],
    ) -> RowResult<Self::Scalar>;
    /// Fuses every row of measurement `m` through its vector update: `out[k]` gets row
    /// `k`'s result. `false`, nothing changed, for an unknown `m` or wrong lengths.
    fn update_measurement(
        &mut self,
        m: usize,
        ys: &[Self::Scalar],
        inputs: &[Self::Scalar],
        out: &mut [RowResult<Self::Scalar>],
    ) -> bool;

    /// Switches row `row` on or off in the row mask.
    fn set_row_enabled(&mut self, row: usize, on: bool);
    /// Freezes state `i` (its gain forced to zero) or releases it.
    fn set_inhibited(&mut self, i: usize, on: bool);

    /// How many times the spec's prediction limit (`prediction_limit = …;` in its
    /// `process` block) has reset the uncertain states since the filter was created: a
    /// caller compares it before and after `predict` to learn that P was reset. Always 0
    /// for a spec without a limit (the default).
    fn prediction_resets(&self) -> u32 {
        0
    }
    /// The number of scalar rows.
    fn row_count(&self) -> usize {
        (0..).take_while(|&r| self.row_name(r).is_some()).count()
    }
    /// The number of parameter fields.
    fn param_count(&self) -> usize {
        (0..).take_while(|&k| self.param_name(k).is_some()).count()
    }
    /// A state element's index by name.
    fn state_index(&self, name: &str) -> Option<usize> {
        (0..self.state().len()).find(|&i| self.state_name(i) == Some(name))
    }
    /// A row's index by name.
    fn row_index(&self, name: &str) -> Option<usize> {
        (0..self.row_count()).find(|&r| self.row_name(r) == Some(name))
    }
    /// The number of state blocks.
    fn block_count(&self) -> usize {
        (0..).take_while(|&k| self.block(k).is_some()).count()
    }
    /// The number of measurements.
    fn measurement_count(&self) -> usize {
        (0..).take_while(|&m| self.measurement(m).is_some()).count()
    }
    /// Entry (i, j) of P (zero where structurally zero or out of range).
    fn covariance_entry(&self, i: usize, j: usize) -> Self::Scalar {
        self.covariance_slot(i, j)
            .and_then(|k| self.covariance().get(k).copied())
            .unwrap_or(<Self::Scalar as crate::Scalar>::ZERO)
    }
    /// Resets P to the diagonal `diag` (one variance per state).
    fn set_diagonal_covariance(&mut self, diag: &[Self::Scalar]) {
        let zero = <Self::Scalar as crate::Scalar>::ZERO;
        self.covariance_mut().iter_mut().for_each(|p| *p = zero);
        for (i, &d) in diag.iter().enumerate() {
            if let Some(k) = self.covariance_slot(i, i) {
                if let Some(p) = self.covariance_mut().get_mut(k) {
                    *p = d;
                }
            }
        }
    }
    /// A measurement's index by name.
    fn measurement_index(&self, name: &str) -> Option<usize> {
        (0..self.measurement_count()).find(|&m| self.measurement(m).is_some_and(|s| s.name == name))
    }
}
