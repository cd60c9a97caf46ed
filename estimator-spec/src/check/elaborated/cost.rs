//! The state dimension, row count and estimated generation cost of a checked spec,
//! against [`MAX_STATES`], [`MAX_ROWS`] and [`MAX_GENERATION_COST`].
//!
//! The estimate is an upper bound of the scalar products the code generator forms,
//! from the state blocks each expression reads (it does not know which elements are
//! structurally zero, so it counts the covariance as dense):
//! - `predict`: `F P Fᵀ` on the `n(n+1)/2` entries of P, where row `i` of F has `dᵢ`
//!   entries (the state elements element `i`'s equation reads; 1 without an equation):
//!   `(Σᵢ dᵢ)² / 2`;
//! - each measurement row: `n·s` for `u = P Hᵀ` (`s`: the state elements the row's model
//!   reads) and `n(n+1)/2` for the rank-one correction;
//! - each equation and model: its elaborated size times the elements it reads (its
//!   derivatives).

use crate::diag::Diagnostic;
use crate::limits::{
    MAX_GENERATION_COST, MAX_INPUT_VALUES, MAX_PARAM_VALUES, MAX_ROWS, MAX_STATES,
};
use crate::model::{Estimator, Span};

use super::Measure;

/// Reports a spec whose state, rows or estimated cost is beyond the limits.
/// `transitions` are `(state block, measure of its equation)`, `models` the measures of
/// the measurement models.
pub fn check(
    spec: &Estimator,
    transitions: &[(usize, Measure)],
    models: &[Measure],
    diags: &mut Vec<Diagnostic>,
) {
    let n = spec.state_len();
    if n > MAX_STATES {
        diags.push(too_many(
            spec,
            "states",
            n,
            MAX_STATES,
            first_state_over(spec),
        ));
        return;
    }
    let values = [
        (
            "parameter values",
            spec.param_len(),
            MAX_PARAM_VALUES,
            spec.params.first().map(|p| p.span),
        ),
        (
            "input values",
            spec.input_len(),
            MAX_INPUT_VALUES,
            spec.inputs.first().map(|i| i.span),
        ),
    ];
    for (what, n, max, at) in values {
        if n > max {
            diags.push(too_many(spec, what, n, max, at.unwrap_or_default()));
            return;
        }
    }
    let rows = spec.row_count();
    if rows > MAX_ROWS {
        let at = spec
            .measurements
            .first()
            .map_or(Span::default(), |m| m.span);
        diags.push(too_many(spec, "measurement rows", rows, MAX_ROWS, at));
        return;
    }
    let cost = estimate(spec, transitions, models);
    if cost.total() > MAX_GENERATION_COST {
        diags.push(too_costly(spec, &cost));
    }
}

/// The parts of the estimate.
#[derive(Debug, Default)]
pub struct Cost {
    pub predict: u64,
    pub rows: u64,
    pub derivatives: u64,
}

impl Cost {
    pub fn total(&self) -> u64 {
        self.predict
            .saturating_add(self.rows)
            .saturating_add(self.derivatives)
    }
}

/// How many state elements a set of reads has.
fn count(reads: u64) -> u64 {
    u64::from(reads.count_ones())
}

pub fn estimate(spec: &Estimator, transitions: &[(usize, Measure)], models: &[Measure]) -> Cost {
    let n = spec.state_len() as u64;
    let triangle = n * (n + 1) / 2;
    let mut f_entries = 0u64;
    for (b, block) in spec.states.iter().enumerate() {
        let equation = transitions.iter().find(|(s, _)| *s == b).map(|(_, m)| m);
        for k in 0..block.len() {
            let d = equation.map_or(1, |m| count(m.reads.get(k).copied().unwrap_or(0)));
            f_entries = f_entries.saturating_add(d);
        }
    }
    let mut cost = Cost {
        predict: f_entries.saturating_mul(f_entries) / 2,
        ..Cost::default()
    };
    for m in models {
        for &reads in &m.reads {
            let per_row = n.saturating_mul(count(reads)).saturating_add(triangle);
            cost.rows = cost.rows.saturating_add(per_row);
        }
    }
    for m in transitions.iter().map(|(_, m)| m).chain(models) {
        let d = m.size.saturating_mul(count(m.all_reads()));
        cost.derivatives = cost.derivatives.saturating_add(d);
    }
    cost
}

fn first_state_over(spec: &Estimator) -> Span {
    let mut total = 0;
    for s in &spec.states {
        total += s.len();
        if total > MAX_STATES {
            return s.span;
        }
    }
    Span::default()
}

fn too_many(spec: &Estimator, what: &str, n: usize, max: usize, at: Span) -> Diagnostic {
    Diagnostic::new(at, format!("too many {what} for the code generator"))
        .label(format!(
            "estimator `{}` has {n} {what}, expected at most {max}",
            spec.name
        ))
        .note(
            "see the limits in docs/spec-language.md; independent parts can be separate estimators",
        )
}

fn too_costly(spec: &Estimator, cost: &Cost) -> Diagnostic {
    let at = spec.states.first().map_or(Span::default(), |s| s.span);
    Diagnostic::new(at, "estimator too large for the code generator")
        .label(format!(
            "estimated generation cost {}, expected at most {MAX_GENERATION_COST}",
            cost.total()
        ))
        .note(format!(
            "{} states: predict ~{} products (F P Fᵀ), the {} measurement rows ~{}, derivatives ~{}",
            spec.state_len(),
            cost.predict,
            spec.row_count(),
            cost.rows,
            cost.derivatives
        ))
        .note("see the limits in docs/spec-language.md: fewer states, equations that read fewer blocks, or fewer rows")
}
