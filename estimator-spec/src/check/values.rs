//! Constant-valued keys: evaluating a constant expression and fitting its value to
//! what a key needs (an exact type, one value per element, a positive number...).

use crate::ast;
use crate::diag::Diagnostic;
use crate::model::{Estimator, Precision, Shape, Span, Type};

use super::consts::{eval, Value};
use super::names::Names;
use super::types::Scope;

/// Types and evaluates a constant expression; reports non-constant parts and
/// non-finite results.
pub fn constant(e: &ast::Expr, names: &Names, diags: &mut Vec<Diagnostic>) -> Option<Value> {
    let scope = Scope {
        names,
        locals: &[],
        broken_locals: &[],
        constant: true,
    };
    let typed = scope.typed(e, diags)?;
    let Some(value) = eval(&typed) else {
        diags.push(
            Diagnostic::new(e.span, "expected a constant expression").label("cannot be evaluated"),
        );
        return None;
    };
    if let Some(i) = value.data.iter().position(|v| !v.is_finite()) {
        let which = element(value.shape, i);
        diags.push(
            Diagnostic::new(e.span, "constant is not finite")
                .label(format!("{which}evaluates to {}", value.data[i]))
                .note("expected a finite number (check for a division by zero, a logarithm of a non-positive number or an overflow)"),
        );
        return None;
    }
    Some(value)
}

/// "element 2 " for a non-scalar, "" for a scalar.
fn element(shape: Shape, i: usize) -> String {
    if shape == Shape::Scalar {
        String::new()
    } else {
        format!("element {i} ")
    }
}

/// The value as exactly `ty` (a quaternion takes 4 values).
pub fn exact(
    value: Value,
    ty: Type,
    what: &str,
    span: Span,
    diags: &mut Vec<Diagnostic>,
) -> Option<Vec<f64>> {
    if value.shape == ty.shape() {
        return Some(value.data);
    }
    let (n, found) = (ty.len(), value.shape.len());
    let d = if n == found {
        Diagnostic::new(span, format!("wrong shape for {what}"))
            .label(format!("expected a {ty} value, found {}", value.shape))
    } else {
        Diagnostic::new(span, format!("wrong number of elements for {what}")).label(format!(
            "expected {n} {} ({ty}), found {found}",
            plural(n, "value")
        ))
    };
    diags.push(d);
    None
}

/// One value per element of a `shape` (given in that shape or as a flat vector), or a
/// scalar for all of them.
pub fn per_element(
    value: Value,
    shape: Shape,
    what: &str,
    span: Span,
    diags: &mut Vec<Diagnostic>,
) -> Option<Vec<f64>> {
    let n = shape.len();
    if value.shape == Shape::Scalar {
        return Some(vec![value.data[0]; n]);
    }
    if value.shape == shape || value.shape == Shape::Vector(n) {
        return Some(value.data);
    }
    diags.push(
        Diagnostic::new(span, format!("wrong number of elements for {what}")).label(format!(
            "expected a scalar or {n} {} (one per element), found {}",
            plural(n, "value"),
            value.shape
        )),
    );
    None
}

/// Checks that every value is > 0.
pub fn positive(values: &[f64], what: &str, span: Span, diags: &mut Vec<Diagnostic>) -> bool {
    let Some(i) = values.iter().position(|v| *v <= 0.0) else {
        return true;
    };
    let which = if values.len() > 1 {
        format!("element {i} is ")
    } else {
        String::new()
    };
    diags.push(
        Diagnostic::new(span, format!("{what} must be positive"))
            .label(format!("{which}{}, expected a value > 0", values[i])),
    );
    false
}

/// A positive finite scalar constant.
pub fn positive_scalar(
    e: &ast::Expr,
    what: &str,
    names: &Names,
    diags: &mut Vec<Diagnostic>,
) -> Option<f64> {
    let value = constant(e, names, diags)?;
    let v = exact(value, Type::Scalar, what, e.span, diags)?;
    positive(&v, what, e.span, diags).then(|| v[0])
}

pub fn plural(n: usize, word: &str) -> String {
    if n == 1 {
        word.to_string()
    } else {
        format!("{word}s")
    }
}

/// Reports the constants of an `f32` spec that `f32` cannot hold: beyond its range
/// (the literal would not compile) or so small that they round to zero (a variance of 0).
pub fn fit_precision(spec: &Estimator, diags: &mut Vec<Diagnostic>) {
    if spec.precision != Precision::F32 {
        return;
    }
    let mut values: Vec<(String, Span, &[f64])> = Vec::new();
    for s in &spec.states {
        values.push((format!("`init` of `{}`", s.name), s.span, &s.init));
        values.push((format!("`init_var` of `{}`", s.name), s.span, &s.init_var));
        if let Some(n) = &s.noise {
            values.push((format!("the noise of `{}`", s.name), s.span, &n.values));
        }
    }
    for p in &spec.params {
        values.push((format!("the default of `{}`", p.name), p.span, &p.default));
    }
    for m in &spec.measurements {
        values.push((format!("the variance of `{}`", m.name), m.span, &m.variance));
        if let Some(g) = &m.gate {
            values.push((
                format!("the gate of `{}`", m.name),
                m.span,
                std::slice::from_ref(g),
            ));
        }
        if let Some(b) = &m.bound {
            values.push((
                format!("the bound of `{}`", m.name),
                m.span,
                std::slice::from_ref(b),
            ));
        }
        values.push((
            format!("the delay of `{}`", m.name),
            m.span,
            std::slice::from_ref(&m.delay),
        ));
    }
    for (what, span, data) in values {
        if let Some(v) = data.iter().find(|v| !fits_f32(**v)) {
            diags.push(
                Diagnostic::new(span, format!("{what} does not fit in f32"))
                    .label(format!("{v} is out of f32's range"))
                    .note("expected a magnitude between 1.4e-45 and 3.4e38, or 0 (the spec's precision is f32)"),
            );
        }
    }
}

fn fits_f32(v: f64) -> bool {
    let f = v as f32;
    f.is_finite() && (v == 0.0 || f != 0.0)
}
