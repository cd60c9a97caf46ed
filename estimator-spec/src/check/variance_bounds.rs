//! Covariance safeguards written in a spec: a state block's variance floor and ceiling
//! (`floor = …;`, `ceiling = …;`: a scalar or one value per element) and the process's
//! maximum prediction interval (`prediction_limit = …;` in a `process` block, seconds).
//!
//! An error-state quaternion's covariance is its rotation error `δθ` (three components at
//! the indices of `q_1..q_3`; `q_0` has none), so its floor and ceiling are a scalar or
//! three values; they are stored per element of the block with `q_0`'s entry unused.

use crate::ast;
use crate::diag::Diagnostic;
use crate::model::{Shape, Span, StateBlock};

use super::consts::Value;
use super::names::Names;
use super::values::{constant, per_element, positive, positive_scalar};

/// The `floor` and `ceiling` of a state block as evaluated, resolved once the whole body
/// is read (`error_state` may come after them).
#[derive(Default)]
pub struct Pending {
    floor: Option<(Value, Span)>,
    ceiling: Option<(Value, Span)>,
}

impl Pending {
    /// Evaluates `floor` or `ceiling` (`key`).
    pub fn read(
        &mut self,
        key: &str,
        value: &ast::Expr,
        names: &Names,
        diags: &mut Vec<Diagnostic>,
    ) {
        let Some(v) = constant(value, names, diags) else {
            return;
        };
        let slot = if key == "floor" {
            &mut self.floor
        } else {
            &mut self.ceiling
        };
        *slot = Some((v, value.span));
    }

    /// Fits the values to `block` and checks them: floors ≥ 0, ceilings > 0, no ceiling
    /// below its floor.
    pub fn resolve(self, block: &mut StateBlock, diags: &mut Vec<Diagnostic>) {
        let floor = self.floor.and_then(|(v, at)| {
            let v = fit(v, block, "`floor`", at, diags)?;
            not_negative(&v, at, diags).then_some((v, at))
        });
        let ceiling = self.ceiling.and_then(|(v, at)| {
            let v = fit(v, block, "`ceiling`", at, diags)?;
            positive(&v, "`ceiling`", at, diags).then_some((v, at))
        });
        if let (Some((f, f_at)), Some((c, c_at))) = (&floor, &ceiling) {
            let skip = usize::from(block.error_state);
            if let Some(i) = (skip..f.len()).find(|&i| c[i] < f[i]) {
                diags.push(
                    Diagnostic::new(*c_at, "`ceiling` below `floor`")
                        .label(format!(
                            "{}{}, below the floor {}",
                            which(f.len(), i),
                            c[i],
                            f[i]
                        ))
                        .secondary(*f_at, "the floor")
                        .note("expected each ceiling ≥ its floor"),
                );
                return;
            }
        }
        block.floor = floor.map(|(v, _)| v);
        block.ceiling = ceiling.map(|(v, _)| v);
    }
}

/// One value per element of the block; an error-state quaternion takes a scalar or one
/// value per component of `δθ` (`q_0`'s entry then 0, unused).
fn fit(
    v: Value,
    block: &StateBlock,
    what: &str,
    at: Span,
    diags: &mut Vec<Diagnostic>,
) -> Option<Vec<f64>> {
    if !block.error_state {
        return per_element(v, block.ty.shape(), what, at, diags);
    }
    match v.shape {
        Shape::Scalar => Some(vec![v.data[0]; 4]),
        Shape::Vector(3) => Some([&[0.0][..], &v.data].concat()),
        found => {
            diags.push(
                Diagnostic::new(at, format!("wrong number of elements for {what}"))
                    .label(format!(
                        "expected a scalar or 3 values (one per component of δθ), found {found}"
                    ))
                    .note(format!(
                        "`{}` is an error-state quaternion: its covariance is the rotation error \
                         δθ, `{}` has none",
                        block.name,
                        block.element_name(0)
                    )),
            );
            None
        }
    }
}

fn not_negative(values: &[f64], at: Span, diags: &mut Vec<Diagnostic>) -> bool {
    let Some(i) = values.iter().position(|v| *v < 0.0) else {
        return true;
    };
    diags.push(
        Diagnostic::new(at, "`floor` must not be negative")
            .label(format!(
                "{}{}, expected a value ≥ 0",
                which(values.len(), i),
                values[i]
            ))
            .note("a floor is the smallest variance a state keeps (0: none)"),
    );
    false
}

fn which(n: usize, i: usize) -> String {
    if n > 1 {
        format!("element {i} is ")
    } else {
        String::new()
    }
}

/// `prediction_limit = …;` of a process body: a positive number of seconds, given once.
pub fn prediction_limit(
    key: &ast::Name,
    value: &ast::Expr,
    first: &mut Option<Span>,
    names: &Names,
    diags: &mut Vec<Diagnostic>,
) -> Option<f64> {
    if let Some(first) = *first {
        diags.push(super::state::duplicate_key(key, first));
        return None;
    }
    *first = Some(key.span);
    positive_scalar(value, "`prediction_limit`", names, diags)
}
