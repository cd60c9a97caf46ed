//! State block bodies: `init`, `init_var`, `noise density|variance`, `renormalize`,
//! `error_state`, `floor`, `ceiling` (the last two: [`super::variance_bounds`]).

use std::collections::HashMap;

use crate::ast::{self, Body, ExprKind, Name, Stmt};
use crate::diag::Diagnostic;
use crate::model::{NoiseKind, ProcessNoise, Span, StateBlock, Type};

use super::names::{suggest, Names};
use super::values::{constant, exact, per_element, positive};

const KEYS: [&str; 7] = [
    "init",
    "init_var",
    "noise",
    "renormalize",
    "error_state",
    "floor",
    "ceiling",
];

/// Fills `block` (which holds the defaults) from its body.
pub fn state_body(block: &mut StateBlock, body: &Body, names: &Names, diags: &mut Vec<Diagnostic>) {
    let mut seen: HashMap<String, Span> = HashMap::new();
    let mut bounds = super::variance_bounds::Pending::default();
    for stmt in &body.stmts {
        let (key, sub, value) = match stmt {
            Stmt::Let { name, .. } => {
                diags.push(
                    Diagnostic::new(name.span, "`let` is not allowed in a state block")
                        .label("unexpected `let`")
                        .note("expected one of: init, init_var, noise density, noise variance, renormalize, error_state, floor, ceiling"),
                );
                continue;
            }
            Stmt::Assign {
                key, sub, value, ..
            } => (key, sub, value),
        };
        if !accept_key(key, "a state block", &KEYS, &mut seen, diags) {
            continue;
        }
        if key.text != "noise" {
            if let Some(sub) = sub {
                diags.push(
                    Diagnostic::new(
                        sub.span,
                        format!("unexpected `{}` after `{}`", sub.text, key.text),
                    )
                    .label("expected `=`"),
                );
                continue;
            }
        }
        match key.text.as_str() {
            "init" => {
                let what = "`init`";
                if let Some(v) = constant(value, names, diags)
                    .and_then(|v| exact(v, block.ty, what, value.span, diags))
                {
                    block.init = v;
                }
            }
            "init_var" => {
                if let Some(v) = per_element_positive(value, block.ty, "`init_var`", names, diags) {
                    block.init_var = v;
                }
            }
            "floor" | "ceiling" => bounds.read(&key.text, value, names, diags),
            "noise" => {
                let kind = match sub.as_ref().map(|s| s.text.as_str()) {
                    Some("density") => NoiseKind::Density,
                    Some("variance") => NoiseKind::Variance,
                    _ => {
                        let at = sub.as_ref().map_or(key.span, |s| s.span);
                        diags.push(
                            Diagnostic::new(at, "expected `density` or `variance` after `noise`")
                                .label("expected `noise density = ...` or `noise variance = ...`"),
                        );
                        continue;
                    }
                };
                if let Some(values) =
                    per_element_positive(value, block.ty, "the noise", names, diags)
                {
                    block.noise = Some(ProcessNoise { kind, values });
                }
            }
            _ => {
                let Some(flag) = boolean(value, diags) else {
                    continue;
                };
                if block.ty != Type::Quat {
                    diags.push(
                        Diagnostic::new(
                            key.span,
                            format!("`{}` only applies to a quaternion block", key.text),
                        )
                        .label(format!("`{}` is {}, not quat", block.name, block.ty)),
                    );
                    continue;
                }
                if key.text == "error_state" {
                    block.error_state = flag;
                } else {
                    block.renormalize = flag;
                }
            }
        }
    }
    bounds.resolve(block, diags);
}

fn per_element_positive(
    value: &ast::Expr,
    ty: Type,
    what: &str,
    names: &Names,
    diags: &mut Vec<Diagnostic>,
) -> Option<Vec<f64>> {
    let v = constant(value, names, diags)?;
    let v = per_element(v, ty.shape(), what, value.span, diags)?;
    positive(&v, what, value.span, diags).then_some(v)
}

pub(super) fn boolean(value: &ast::Expr, diags: &mut Vec<Diagnostic>) -> Option<bool> {
    match &value.kind {
        ExprKind::Name(n) if n.text == "true" => Some(true),
        ExprKind::Name(n) if n.text == "false" => Some(false),
        _ => {
            diags.push(
                Diagnostic::new(value.span, "expected `true` or `false`").label("not a boolean"),
            );
            None
        }
    }
}

/// "unknown key" with the keys allowed in `place`.
pub fn unknown_key(key: &Name, place: &str, keys: &[&str]) -> Diagnostic {
    let d = Diagnostic::new(key.span, format!("unknown key `{}` in {place}", key.text))
        .label("not a key of this block");
    match suggest(&key.text, keys.iter().copied()) {
        Some(s) => d.note(format!("did you mean `{s}`?")),
        None => d.note(format!("expected one of: {}", keys.join(", "))),
    }
}

/// Checks one `key = value` of a block body: a known key, given once. Reports the problem
/// and returns `false` otherwise.
pub fn accept_key(
    key: &Name,
    place: &str,
    keys: &[&str],
    seen: &mut HashMap<String, Span>,
    diags: &mut Vec<Diagnostic>,
) -> bool {
    if !keys.contains(&key.text.as_str()) {
        diags.push(unknown_key(key, place, keys));
        return false;
    }
    if let Some(first) = seen.insert(key.text.clone(), key.span) {
        diags.push(duplicate_key(key, first));
        return false;
    }
    true
}

pub fn duplicate_key(key: &Name, first: Span) -> Diagnostic {
    Diagnostic::new(key.span, format!("duplicate key `{}`", key.text))
        .label("given again here")
        .secondary(first, "first given here")
}
