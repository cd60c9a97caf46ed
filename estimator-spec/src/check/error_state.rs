//! Error-state quaternions (`error_state = true;`): the block must stay renormalised, and
//! its process equation, when it has one, must be a right product `q ⊗ p` with `p`
//! independent of `q` — written `q = q + k * omega(v) * q` (`k` a scalar, `omega(v) * q`
//! is `q ⊗ (0, v)`), so `p = (1, k·v)`. The code generator derives the error's
//! Jacobians from `p` (see `codegen::lower::error_state`).

use crate::diag::Diagnostic;
use crate::model::{BinOp, Builtin, Estimator, Expr, ExprKind, Shape};

/// Reports every error-state block that is not renormalised or whose equation is not a
/// right product.
pub fn check(spec: &Estimator, diags: &mut Vec<Diagnostic>) {
    for (k, block) in spec.states.iter().enumerate() {
        if !block.error_state {
            continue;
        }
        if !block.renormalize {
            diags.push(
                Diagnostic::new(
                    block.span,
                    format!(
                        "the error-state quaternion `{}` cannot turn renormalisation off",
                        block.name
                    ),
                )
                .label("`error_state = true` with `renormalize = false`")
                .note("a correction applies q ← q ⊗ (1, δθ/2) and renormalises q"),
            );
        }
        let transition = spec.process.transitions.iter().find(|t| t.state == k);
        if let Some(t) = transition {
            if !is_right_product(&t.value, k) {
                diags.push(
                    Diagnostic::new(
                        t.value.span,
                        format!(
                            "the equation of the error-state quaternion `{}` is not a right \
                             product",
                            block.name
                        ),
                    )
                    .label(format!(
                        "expected `{0} + k * omega(v) * {0}` (k a scalar)",
                        block.name
                    ))
                    .note(
                        "the error-state Jacobians need q⁺ = q ⊗ p with p = (1, k·v) \
                         independent of q",
                    ),
                );
            }
        }
    }
}

/// `q + M * q` with `M` a scalar multiple of `omega(v)`.
fn is_right_product(e: &Expr, q: usize) -> bool {
    let is_q = |e: &Expr| matches!(e.kind, ExprKind::State(s) if s == q);
    match &e.kind {
        ExprKind::Binary(BinOp::Add, a, b) if is_q(a) => match &b.kind {
            ExprKind::Binary(BinOp::Mul, m, x) if is_q(x) => is_scaled_omega(m, q),
            _ => false,
        },
        _ => false,
    }
}

/// `omega(v)`, `k * omega(v)`, `omega(v) * k` or `omega(v) / k`, with neither `k` nor `v`
/// reading the quaternion `q`.
fn is_scaled_omega(m: &Expr, q: usize) -> bool {
    let scalar = |e: &Expr| e.shape == Shape::Scalar && !reads_state(e, q);
    match &m.kind {
        ExprKind::Call(Builtin::Omega, args) => args.iter().all(|a| !reads_state(a, q)),
        ExprKind::Binary(BinOp::Mul, a, b) => {
            (scalar(a) && is_scaled_omega(b, q)) || (scalar(b) && is_scaled_omega(a, q))
        }
        ExprKind::Binary(BinOp::Div, a, b) => scalar(b) && is_scaled_omega(a, q),
        _ => false,
    }
}

/// Whether `e` reads state block `q` (a `let` counts as reading it: its value is not
/// looked into).
fn reads_state(e: &Expr, q: usize) -> bool {
    match &e.kind {
        ExprKind::State(s) => *s == q,
        ExprKind::Local(_) => true,
        ExprKind::Num(_) | ExprKind::Param(_) | ExprKind::Input(_) | ExprKind::Period => false,
        ExprKind::Neg(a) | ExprKind::Pow(a, _) | ExprKind::Index(a, _) => reads_state(a, q),
        ExprKind::Index2(a, _, _) => reads_state(a, q),
        ExprKind::Binary(_, a, b) => reads_state(a, q) || reads_state(b, q),
        ExprKind::Literal(items) | ExprKind::Call(_, items) => {
            items.iter().any(|a| reads_state(a, q))
        }
    }
}
