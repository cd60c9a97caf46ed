//! Recovery from an innovation-gate lock-out. A filter whose estimate has drifted far
//! enough rejects every sample of a measurement at its gate (`ν² > γ·s`) and, gated, never
//! comes back: the classic failure of gated filters (PX4's EKF2 resets a state once its
//! aiding has been rejected for a few seconds). The run loop watches every row: when a
//! row's every sample has been gated for `gate_timeout` seconds ([`DEFAULT_GATE_TIMEOUT`]),
//! its measurement's gate is reopened — its samples fused ungated, and counted — until the
//! row fits the gate again.

/// Seconds of gated samples after which a measurement's gate is reopened.
pub const DEFAULT_GATE_TIMEOUT: f64 = 5.0;

/// The gate state of one row over a run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GateWatch {
    /// The time of the first gated sample since the last one that fitted.
    gated_since: Option<f64>,
    /// Samples are fused ungated until one fits the gate.
    reopened: bool,
}

/// What one sample of a row did against the gate.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GateOutcome {
    /// Accepted with `ν² ≤ γ·s`.
    pub fitted: bool,
    /// Gated, or accepted ungated with `ν² > γ·s`.
    pub outside: bool,
}

impl GateWatch {
    /// Whether the sample at `t` is fused with the gate open: every sample has been
    /// outside the gate for `timeout` seconds, or the gate is open already.
    pub fn open_at(&mut self, t: f64, timeout: f64) -> bool {
        if self.gated_since.is_some_and(|t0| t - t0 >= timeout) {
            self.reopened = true;
        }
        self.reopened
    }

    /// Records the outcome of the sample at `t`.
    pub fn record(&mut self, t: f64, outcome: GateOutcome) {
        if outcome.fitted {
            *self = GateWatch::default();
        } else if outcome.outside && self.gated_since.is_none() {
            self.gated_since = Some(t);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const OUT: GateOutcome = GateOutcome {
        fitted: false,
        outside: true,
    };
    const FIT: GateOutcome = GateOutcome {
        fitted: true,
        outside: false,
    };
    const NEITHER: GateOutcome = GateOutcome {
        fitted: false,
        outside: false,
    };

    /// (time, outcome of the sample at that time, whether it is fused with the gate open).
    #[test]
    fn the_gate_reopens_after_the_timeout_and_closes_on_the_first_fit() {
        let steps = [
            (0.0, FIT, false),
            (1.0, OUT, false),     // the streak starts
            (3.0, NEITHER, false), // a non-finite sample neither ends nor starts it
            (5.9, OUT, false),
            (6.0, OUT, true), // 5 s after the first gated sample
            (7.0, OUT, true), // still outside: stays open
            (8.0, FIT, true), // fused open, fits: closes
            (9.0, OUT, false),
            (13.0, FIT, false),
            (14.0, OUT, false), // a new streak from 14 s
            (18.9, OUT, false),
            (19.0, OUT, true),
        ];
        let mut w = GateWatch::default();
        for (t, outcome, open) in steps {
            assert_eq!(w.open_at(t, DEFAULT_GATE_TIMEOUT), open, "t = {t}");
            w.record(t, outcome);
        }
    }

    #[test]
    fn an_infinite_timeout_never_reopens() {
        let mut w = GateWatch::default();
        for t in 0..1000 {
            assert!(!w.open_at(f64::from(t), f64::INFINITY));
            w.record(f64::from(t), OUT);
        }
    }
}
