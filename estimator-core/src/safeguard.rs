//! Covariance safeguards for any [`Filter`], each keeping P symmetric and positive
//! semi-definite:
//! - [`reset_states`]: a block of states (yaw after a magnetic disturbance, a position after
//!   a long outage) forgotten — its rows and columns of P zeroed, its variances set: P
//!   becomes block-diagonal between the reset states and the others, each block PSD;
//! - [`reset_uncertain`]: after a long prediction without measurements, every state whose
//!   variance grew past its initial variance (or is not finite, or negative) reset to it;
//!   [`PredictionLimit`] calls it once the filter has predicted `max_interval` seconds
//!   since the last accepted row, and tells the caller how many states it reset;
//! - [`clamp_variances`]: variance floors and ceilings per state — a floor adds to the
//!   diagonal (P + D, D ≥ 0), a ceiling scales the state's row and column by
//!   `√(ceiling / P_ii)` (D P D).
//!
//! A filter's health check (`health = true;` in a measurement) is generated into its rows:
//! see [`crate::Reject::NegativeVariance`].
//!
//! ```
//! use estimator_core::{safeguard, Filter};
//!
//! estimator_macros::estimator! {
//!     estimator pair;
//!     period dt = 0.1;
//!     state x: vec2 { init_var = 4.0; }
//!     measurement m: scalar { model = x[0] + x[1]; variance = 1.0; }
//! }
//!
//! let p = |f: &pair::Filter, i, j| Filter::covariance_entry(f, i, j);
//! let psd = |f: &pair::Filter| p(f, 0, 0) * p(f, 1, 1) >= p(f, 0, 1) * p(f, 0, 1);
//! let mut f = pair::Filter::new();
//! assert!(f.update_m(1.0).is_ok()); // s = 9: P = [[20/9, −16/9], [−16/9, 20/9]]
//! assert!(p(&f, 0, 1) < 0.0);
//! // Forget x_1: its row and column zeroed, its variance set.
//! safeguard::reset_states(&mut f, &[1], &[9.0]);
//! assert_eq!((p(&f, 0, 1), p(&f, 1, 1)), (0.0, 9.0));
//! assert!(f.update_m(1.0).is_ok()); // coupled again
//! // P_00 = 20/11, P_11 = 261/110 now: a floor of 3 on x_0, a ceiling of 2 on x_1.
//! assert_eq!(safeguard::clamp_variances(&mut f, &[3.0, 0.0], &[10.0, 2.0]), 2);
//! assert_eq!((p(&f, 0, 0), p(&f, 1, 1)), (3.0, 2.0));
//! assert!(psd(&f) && p(&f, 0, 1) < 0.0);
//! // Every variance above its initial one reset to it: here x_0's 3 is below 4, kept.
//! assert_eq!(safeguard::reset_uncertain(&mut f, &[4.0, 4.0]), 0);
//! assert_eq!(safeguard::reset_uncertain(&mut f, &[2.0, 4.0]), 1);
//! assert_eq!((p(&f, 0, 0), p(&f, 0, 1)), (2.0, 0.0));
//! ```

use crate::filter::Filter;
use crate::scalar::Scalar;

/// Zeroes every stored entry of P in the rows and columns of `states` and sets each one's
/// variance to `variances[k]` (states without a variance, and indices past the end, are
/// skipped). The state values are left as they are.
pub fn reset_states<F: Filter + ?Sized>(f: &mut F, states: &[usize], variances: &[F::Scalar]) {
    let n = f.state().len();
    for (&i, &v) in states.iter().zip(variances) {
        if f.covariance_slot(i, i).is_none() {
            continue;
        }
        for j in 0..n {
            let value = if j == i { v } else { F::Scalar::ZERO };
            set(f, i, j, value);
        }
    }
}

/// Resets (as [`reset_states`]) every state whose variance is above `initial[i]`, not finite
/// or negative, to `initial[i]`; returns how many were reset.
pub fn reset_uncertain<F: Filter + ?Sized>(f: &mut F, initial: &[F::Scalar]) -> usize {
    let mut count = 0;
    for (i, &v0) in initial.iter().enumerate() {
        let Some(k) = f.covariance_slot(i, i) else {
            continue;
        };
        let Some(&p) = f.covariance().get(k) else {
            continue;
        };
        if !(p >= F::Scalar::ZERO && p <= v0) {
            reset_states(f, &[i], &[v0]);
            count += 1;
        }
    }
    count
}

/// Raises each variance below `floor[i]` to it and scales the row and column of each
/// variance above `ceiling[i]` so that it equals the ceiling; returns how many variances
/// changed. A non-finite or negative variance is left to [`reset_uncertain`].
pub fn clamp_variances<F: Filter + ?Sized>(
    f: &mut F,
    floor: &[F::Scalar],
    ceiling: &[F::Scalar],
) -> usize {
    let n = f.state().len();
    let mut count = 0;
    for i in 0..n.min(floor.len()).min(ceiling.len()) {
        let Some(k) = f.covariance_slot(i, i) else {
            continue;
        };
        let Some(&p) = f.covariance().get(k) else {
            continue;
        };
        if p < floor[i] {
            set(f, i, i, floor[i]);
            count += 1;
        } else if p > ceiling[i] && p.is_finite() {
            let scale = (ceiling[i] / p).sqrt();
            for j in (0..n).filter(|&j| j != i) {
                let v = f.covariance_entry(i, j);
                set(f, i, j, v * scale);
            }
            set(f, i, i, ceiling[i]);
            count += 1;
        }
    }
    count
}

fn set<F: Filter + ?Sized>(f: &mut F, i: usize, j: usize, v: F::Scalar) {
    if let Some(k) = f.covariance_slot(i, j) {
        if let Some(p) = f.covariance_mut().get_mut(k) {
            *p = v;
        }
    }
}

/// A maximum prediction interval: once the filter has been predicted for more than
/// `max_interval` seconds since the last accepted row, [`reset_uncertain`] brings every
/// state whose variance outgrew its initial variance back to it (then the count starts
/// again), so that no gap leaves P indefinite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PredictionLimit<S> {
    pub max_interval: S,
    since: S,
}

impl<S: Scalar> PredictionLimit<S> {
    pub fn new(max_interval: S) -> Self {
        PredictionLimit {
            max_interval,
            since: S::ZERO,
        }
    }

    /// Seconds predicted since the last accepted row (or the last reset).
    pub fn since(&self) -> S {
        self.since
    }

    /// After a `predict` over `dt`: the number of states reset (0 within the limit).
    pub fn predicted<F: Filter<Scalar = S> + ?Sized>(
        &mut self,
        f: &mut F,
        dt: S,
        initial: &[S],
    ) -> usize {
        self.since = self.since + dt;
        if self.since > self.max_interval {
            self.since = S::ZERO;
            return reset_uncertain(f, initial);
        }
        0
    }

    /// After a row update: an accepted row restarts the count.
    pub fn fused(&mut self, accepted: bool) {
        if accepted {
            self.since = S::ZERO;
        }
    }
}
