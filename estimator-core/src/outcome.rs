//! What a scalar row update returns: the innovation it fused, or why it fused nothing.

/// Why a measurement row was not fused. The state and covariance are untouched.
///
/// ```
/// use estimator_core::{Innovation, Reject};
///
/// // What a run loop does with a row's result: count it, never stop the filter.
/// let results: [Result<Innovation<f64>, Reject>; 3] = [
///     Ok(Innovation { nu: 0.1, s: 0.04 }),
///     Err(Reject::Gate),
///     Err(Reject::NonFiniteMeasurement),
/// ];
/// let rejected: Vec<&str> = results.iter().filter_map(|r| r.err()).map(Reject::label).collect();
/// assert_eq!(rejected, ["gated", "non-finite"]);
/// let nis: f64 = results.iter().flatten().map(|i| i.nu * i.nu / i.s).sum();
/// assert!((nis - 0.25).abs() < 1e-12);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Reject {
    /// The measurement is NaN or infinite.
    NonFiniteMeasurement,
    /// The measurement's magnitude is above its plausibility bound (`bound_<m>`).
    OutOfRange,
    /// The innovation variance `s = H P Hᵀ + r` is not finite or not positive.
    NonPositiveVariance,
    /// The innovation failed the gate `ν² > γ·s`.
    Gate,
    /// The row is switched off in the filter's row mask (run-time dispatch only).
    Disabled,
    /// The health check (`health = true;` in the measurement): the correction would make
    /// a variance negative (`u_a²/s > P_aa`, PX4's `K H P > P` test).
    NegativeVariance,
}

impl Reject {
    /// Every reason, in declaration order (statistics tables iterate over it).
    pub const ALL: [Reject; 6] = [
        Reject::NonFiniteMeasurement,
        Reject::OutOfRange,
        Reject::NonPositiveVariance,
        Reject::Gate,
        Reject::Disabled,
        Reject::NegativeVariance,
    ];

    /// A short lower-case label (`"gated"`), for statistics and logs.
    pub const fn label(self) -> &'static str {
        match self {
            Reject::NonFiniteMeasurement => "non-finite",
            Reject::OutOfRange => "out of range",
            Reject::NonPositiveVariance => "non-positive variance",
            Reject::Gate => "gated",
            Reject::Disabled => "disabled",
            Reject::NegativeVariance => "negative variance",
        }
    }
}

/// What a fused row reports: the innovation `ν = y − h(x)` and its variance `s`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Innovation<S> {
    pub nu: S,
    pub s: S,
}
