//! Bodies with expressions over the state: the `process` block (lets and next-value
//! equations) and `measurement` blocks (lets, model, variance, gate, bound, rows).

use std::collections::HashMap;

use crate::ast::{self, Body, ExprKind as A, Name, Stmt};
use crate::diag::Diagnostic;
use crate::limits::{MAX_DELAY, MAX_LETS};
use crate::model::{Compass, Expr, ExprKind, Let, Measurement, Process, Span, Transition, Type};

use super::generated_names::check_identifier;
use super::names::{check_free, describe_type, duplicate, suggest, Global, Names};
use super::state::accept_key;
use super::types::{Local, Scope};
use super::values::{constant, exact, per_element, positive, positive_scalar};

const MEASUREMENT_KEYS: [&str; 8] = [
    "model", "variance", "gate", "bound", "rows", "delay", "compass", "health",
];

/// The `let`s of one block, as they are defined.
struct Lets<'a> {
    names: &'a Names,
    locals: Vec<Local>,
    lets: Vec<Let>,
    spans: HashMap<String, Span>,
    /// Whether each let depends on a state (directly or through earlier lets).
    uses_state: Vec<bool>,
    broken: Vec<String>,
    /// `let`s seen (including those past the limit).
    count: usize,
    /// More than [`MAX_LETS`] `let`s: the rest of the block is not checked.
    over: bool,
}

impl<'a> Lets<'a> {
    fn new(names: &'a Names, body: &Body) -> Lets<'a> {
        Lets {
            names,
            locals: Vec::new(),
            lets: Vec::new(),
            spans: HashMap::new(),
            uses_state: Vec::new(),
            broken: body.broken.clone(),
            count: 0,
            over: false,
        }
    }

    fn typed(&self, e: &ast::Expr, diags: &mut Vec<Diagnostic>) -> Option<Expr> {
        if self.over {
            return None;
        }
        Scope {
            names: self.names,
            locals: &self.locals,
            broken_locals: &self.broken,
            constant: false,
        }
        .typed(e, diags)
    }

    fn define(&mut self, name: &Name, value: &ast::Expr, diags: &mut Vec<Diagnostic>) {
        if self.count == MAX_LETS {
            diags.push(
                Diagnostic::new(name.span, "too many `let`s in this block")
                    .label(format!("`let` number {}, expected at most {MAX_LETS}", MAX_LETS + 1))
                    .note("the rest of the block is not checked; see the limits in docs/spec-language.md"),
            );
        }
        self.count += 1;
        if self.count > MAX_LETS {
            self.over = true;
            return;
        }
        let typed = self.typed(value, diags);
        let free = if !check_free(name, diags) {
            false
        } else if let Some((_, first)) = self.names.get(&name.text) {
            diags.push(duplicate(name, first));
            false
        } else if let Some(first) = self.spans.get(&name.text) {
            diags.push(duplicate(name, *first));
            false
        } else {
            true
        };
        match typed {
            Some(value) if free => {
                self.spans.insert(name.text.clone(), name.span);
                self.uses_state.push(uses_state(&value, &self.uses_state));
                self.locals.push(Local {
                    name: name.text.clone(),
                    shape: value.shape,
                });
                self.lets.push(Let {
                    name: name.text.clone(),
                    value,
                });
            }
            _ => self.broken.push(name.text.clone()),
        }
    }
}

/// Whether `e` depends on a state block, directly or through a `let`.
fn uses_state(e: &Expr, lets: &[bool]) -> bool {
    match &e.kind {
        ExprKind::State(_) => true,
        ExprKind::Local(i) => lets.get(*i).copied().unwrap_or(false),
        ExprKind::Num(_) | ExprKind::Param(_) | ExprKind::Input(_) | ExprKind::Period => false,
        ExprKind::Neg(a)
        | ExprKind::Pow(a, _)
        | ExprKind::Index(a, _)
        | ExprKind::Index2(a, _, _) => uses_state(a, lets),
        ExprKind::Binary(_, a, b) => uses_state(a, lets) || uses_state(b, lets),
        ExprKind::Literal(items) | ExprKind::Call(_, items) => {
            items.iter().any(|i| uses_state(i, lets))
        }
    }
}

/// The process model from all `process` bodies (in order).
pub fn process(bodies: &[&Body], names: &Names, diags: &mut Vec<Diagnostic>) -> Process {
    let mut transitions: Vec<Transition> = Vec::new();
    let mut seen: HashMap<usize, Span> = HashMap::new();
    let mut lets: Option<Lets> = None;
    let (mut prediction_limit, mut limit_at) = (None, None);
    for body in bodies {
        let lets = match &mut lets {
            Some(l) => {
                l.broken.extend(body.broken.iter().cloned());
                l
            }
            None => lets.insert(Lets::new(names, body)),
        };
        for stmt in &body.stmts {
            match stmt {
                Stmt::Let { name, value } => lets.define(name, value, diags),
                Stmt::Assign {
                    key, sub, value, ..
                } if sub.is_none() && is_limit_key(key, names) => {
                    prediction_limit = super::variance_bounds::prediction_limit(
                        key,
                        value,
                        &mut limit_at,
                        names,
                        diags,
                    )
                    .or(prediction_limit);
                }
                Stmt::Assign {
                    key, sub, value, ..
                } => {
                    let typed = lets.typed(value, diags);
                    if let Some(sub) = sub {
                        diags.push(
                            Diagnostic::new(sub.span, format!("unexpected `{}`", sub.text))
                                .label("expected `=`")
                                .note("a process equation is `<state block> = <expression>;`"),
                        );
                        continue;
                    }
                    let Some(state) = equation_target(key, lets, names, diags) else {
                        continue;
                    };
                    if let Some(first) = seen.insert(state.0, key.span) {
                        diags.push(
                            Diagnostic::new(
                                key.span,
                                format!("second equation for `{}`", key.text),
                            )
                            .label("a block has at most one equation")
                            .secondary(first, "first equation here"),
                        );
                        continue;
                    }
                    let Some(value) = typed else { continue };
                    if value.shape != state.1.shape() {
                        diags.push(
                            Diagnostic::new(
                                value.span,
                                format!("wrong shape for the equation of `{}`", key.text),
                            )
                            .label(format!("this is {}", value.shape))
                            .secondary(
                                key.span,
                                format!("`{}` is {}", key.text, describe_type(state.1)),
                            ),
                        );
                        continue;
                    }
                    transitions.push(Transition {
                        state: state.0,
                        value,
                    });
                }
            }
        }
    }
    Process {
        lets: lets.map(|l| l.lets).unwrap_or_default(),
        transitions,
        prediction_limit,
    }
}

/// `prediction_limit = …;` in a process body (an equation when a state block has that name).
fn is_limit_key(key: &Name, names: &Names) -> bool {
    key.text == "prediction_limit" && !matches!(names.get(&key.text), Some((Global::State(..), _)))
}

/// The state block an equation is for.
fn equation_target(
    key: &Name,
    lets: &Lets,
    names: &Names,
    diags: &mut Vec<Diagnostic>,
) -> Option<(usize, Type)> {
    let problem = match names.get(&key.text) {
        Some((Global::State(i, ty), _)) => return Some((i, ty)),
        Some((Global::Broken, _)) => return None,
        Some((g, _)) => format!("`{}` is {}", key.text, g.describe()),
        None if lets.spans.contains_key(&key.text) => format!("`{}` is a `let` binding", key.text),
        None if names.is_broken(&key.text) || lets.broken.contains(&key.text) => return None,
        None => format!("there is no state block `{}`", key.text),
    };
    diags.push(
        Diagnostic::new(
            key.span,
            format!("equation for `{}`, which is not a state block", key.text),
        )
        .label(problem)
        .note("equations give the next value of a state block: `<state block> = <expression>;`"),
    );
    None
}

/// A measurement block; `ty` is `None` when its type is invalid (already reported).
pub fn measurement(
    name: &Name,
    ty: Option<Type>,
    doc: &str,
    body: &Body,
    names: &Names,
    diags: &mut Vec<Diagnostic>,
) -> Option<Measurement> {
    let mut lets = Lets::new(names, body);
    let mut seen: HashMap<String, Span> = HashMap::new();
    let (mut model, mut variance, mut gate, mut rows) = (None, None, None, None);
    let (mut bound, mut delay, mut compass) = (None, None, None);
    let mut health = false;
    let mut ok = ty.is_some();
    for stmt in &body.stmts {
        let (key, sub, value) = match stmt {
            Stmt::Let { name, value } => {
                lets.define(name, value, diags);
                continue;
            }
            Stmt::Assign {
                key, sub, value, ..
            } => (key, sub, value),
        };
        if !accept_key(key, "a measurement", &MEASUREMENT_KEYS, &mut seen, diags) {
            continue;
        }
        if let Some(sub) = sub {
            diags.push(
                Diagnostic::new(
                    sub.span,
                    format!("unexpected `{}` after `{}`", sub.text, key.text),
                )
                .label("expected `=`"),
            );
            ok = false;
            continue;
        }
        let result = match key.text.as_str() {
            "model" => lets.typed(value, diags).map(|m| model = Some(m)),
            "variance" => constant(value, names, diags).map(|v| variance = Some((v, value.span))),
            "gate" => positive_scalar(value, "the gate", names, diags).map(|g| gate = Some(g)),
            "bound" => positive_scalar(value, "the bound", names, diags).map(|b| bound = Some(b)),
            "delay" => delay_seconds(value, names, diags).map(|d| delay = Some(d)),
            "health" => super::state::boolean(value, diags).map(|h| health = h),
            "compass" => {
                compass_reference(value, names, diags).map(|c| compass = Some((c, value.span)))
            }
            _ => row_names(value, diags).map(|r| rows = Some((r, value.span))),
        };
        ok &= result.is_some();
    }
    let missing = |key: &str, example: &str| {
        Diagnostic::new(
            name.span,
            format!("measurement `{}` has no `{key}`", name.text),
        )
        .label(format!("expected `{key} = {example};` in this block"))
    };
    for (key, given, example) in [
        ("model", seen.contains_key("model"), "<expression>"),
        ("variance", seen.contains_key("variance"), "<constant>"),
    ] {
        if !given && !body.broken.iter().any(|b| b == key) {
            diags.push(missing(key, example));
            ok = false;
        }
    }
    let ty = ty?;
    let compass = match compass {
        Some((reference, span)) => match compass_attitude(ty, span, names, diags) {
            Some(attitude) => Some(Compass {
                reference,
                attitude,
            }),
            None => {
                ok = false;
                None
            }
        },
        None => None,
    };
    let rows = match rows {
        Some((rows, span)) if rows.len() != ty.len() => {
            diags.push(
                Diagnostic::new(span, "wrong number of row names").label(format!(
                    "expected {} (one per row of {ty}), found {}",
                    ty.len(),
                    rows.len()
                )),
            );
            None
        }
        Some((rows, _)) => Some(rows.into_iter().map(|r| r.text).collect()),
        None => Some(default_rows(ty)),
    };
    let variance = variance.and_then(|(v, span)| {
        let v = per_element(v, ty.shape(), "the variance", span, diags)?;
        positive(&v, "the variance", span, diags).then_some(v)
    });
    let model = model.and_then(|m| checked_model(m, name, ty, &lets.uses_state, diags));
    if !ok {
        return None;
    }
    Some(Measurement {
        name: name.text.clone(),
        doc: doc.to_string(),
        ty,
        rows: rows?,
        lets: lets.lets,
        model: model?,
        variance: variance?,
        gate,
        bound,
        delay: delay.unwrap_or(0.0),
        compass,
        health,
        span: name.span,
    })
}

/// `delay = c;`: a constant number of seconds from 0 to [`MAX_DELAY`].
fn delay_seconds(value: &ast::Expr, names: &Names, diags: &mut Vec<Diagnostic>) -> Option<f64> {
    let v = constant(value, names, diags)?;
    let d = exact(v, Type::Scalar, "the delay", value.span, diags)?[0];
    if (0.0..=MAX_DELAY).contains(&d) {
        return Some(d);
    }
    diags.push(
        Diagnostic::new(value.span, "delay out of range")
            .label(format!(
                "{d} s, expected a number of seconds from 0 to {MAX_DELAY}"
            ))
            .note(
                "a sample arrives this long after the time it measures; the run loop fuses \
                 it against the state of that time",
            ),
    );
    None
}

/// `compass = p;`: the name of a `vec3` parameter, the reference field in NED.
fn compass_reference(
    value: &ast::Expr,
    names: &Names,
    diags: &mut Vec<Diagnostic>,
) -> Option<String> {
    let expected = "expected the name of a vec3 parameter: the reference field in NED \
                    (e.g. `compass = m_ned;`)";
    let A::Name(n) = &value.kind else {
        diags.push(Diagnostic::new(value.span, "expected a parameter name").label(expected));
        return None;
    };
    let problem = match names.get(&n.text) {
        Some((Global::Param(_, Type::Vector(3)), _)) => return Some(n.text.clone()),
        Some((Global::Broken, _)) => return None,
        Some((Global::Param(_, ty), _)) => format!("`{}` is a {}", n.text, describe_type(ty)),
        Some((g, _)) => format!("`{}` is {}", n.text, g.describe()),
        None if names.is_broken(&n.text) => return None,
        None => match suggest(&n.text, names.all()) {
            Some(s) => format!("there is no parameter `{}` (did you mean `{s}`?)", n.text),
            None => format!("there is no parameter `{}`", n.text),
        },
    };
    diags.push(
        Diagnostic::new(n.span, "the compass reference must be a vec3 parameter")
            .label(problem)
            .note(expected),
    );
    None
}

/// `a, b` or `none`.
fn listed(names: &[&str]) -> String {
    if names.is_empty() {
        "none".to_owned()
    } else {
        names.join(", ")
    }
}

/// A `compass` measurement is a scalar (the yaw error) in an estimator with exactly one
/// quaternion state (the attitude) and one `quat` input (the attitude the field is
/// levelled with, which the run loop sets); that input's name.
fn compass_attitude(
    ty: Type,
    span: Span,
    names: &Names,
    diags: &mut Vec<Diagnostic>,
) -> Option<String> {
    let of = |want: fn(Global) -> bool| {
        let mut v: Vec<&str> = names
            .all()
            .filter(|n| names.get(n).is_some_and(|(g, _)| want(g)))
            .collect();
        v.sort_unstable();
        v
    };
    let quats = of(|g| matches!(g, Global::State(_, Type::Quat)));
    let inputs = of(|g| matches!(g, Global::Input(_, Type::Quat)));
    let problem = if ty != Type::Scalar {
        format!(
            "the measurement is a {}, expected a scalar: the yaw error",
            describe_type(ty)
        )
    } else if quats.len() != 1 {
        format!(
            "quaternion states: {}; expected one, the attitude",
            listed(&quats)
        )
    } else if inputs.len() != 1 {
        format!(
            "quat inputs: {}; expected one, the attitude the field is levelled with \
             (`input q_hat: quat;`), which the run loop sets",
            listed(&inputs)
        )
    } else {
        return inputs.first().map(|s| (*s).to_owned());
    };
    diags.push(
        Diagnostic::new(span, "a compass measurement needs a scalar, one attitude and one quat input")
            .label(problem)
            .note("see `estimator_core::compass`: `input q_hat: quat;` and the model `(r[1, 0] - r[0, 1]) / 2` with `r = transpose(dcm(q)) * dcm(q_hat)`"),
    );
    None
}

/// Checks a measurement model's shape and that it depends on the state.
fn checked_model(
    model: Expr,
    name: &Name,
    ty: Type,
    lets_use_state: &[bool],
    diags: &mut Vec<Diagnostic>,
) -> Option<Expr> {
    if model.shape != ty.shape() {
        diags.push(
            Diagnostic::new(
                model.span,
                format!("wrong shape for the model of `{}`", name.text),
            )
            .label(format!("this is {}", model.shape))
            .secondary(name.span, format!("declared {}", describe_type(ty))),
        );
        return None;
    }
    if !uses_state(&model, lets_use_state) {
        diags.push(
            Diagnostic::new(model.span, format!("measurement `{}` does not depend on the state", name.text))
                .label("uses no state block")
                .note("a measurement must be a function of at least one state block (parameters, inputs and the period do not count)"),
        );
        return None;
    }
    Some(model)
}

/// `[a, b, c]`: distinct identifiers.
fn row_names(value: &ast::Expr, diags: &mut Vec<Diagnostic>) -> Option<Vec<Name>> {
    let expected = || {
        Diagnostic::new(value.span, "expected a list of row names")
            .label("expected `[name, name, ...]`")
    };
    let A::Literal(items) = &value.kind else {
        diags.push(expected());
        return None;
    };
    let mut names: Vec<Name> = Vec::new();
    for item in items {
        let A::Name(n) = &item.kind else {
            diags.push(
                Diagnostic::new(item.span, "expected a row name").label("expected an identifier"),
            );
            return None;
        };
        if let Some(first) = names.iter().find(|m| m.text == n.text) {
            diags.push(
                Diagnostic::new(n.span, format!("duplicate row name `{}`", n.text))
                    .label("given again here")
                    .secondary(first.span, "first given here"),
            );
            return None;
        }
        if !check_identifier(n, diags) {
            return None;
        }
        names.push(n.clone());
    }
    Some(names)
}

/// `x, y, z` for three rows, `""` for a scalar, else `0, 1, ...`.
pub fn default_rows(ty: Type) -> Vec<String> {
    match ty {
        Type::Scalar => vec![String::new()],
        Type::Vector(3) => ["x", "y", "z"].map(String::from).to_vec(),
        t => (0..t.len()).map(|i| i.to_string()).collect(),
    }
}
