//! The checker: turns a parsed [`ast::File`] into a checked [`Estimator`], reporting
//! every semantic error (names, types, shapes, constants, required items).

mod block;
pub mod consts;
mod elaborated;
mod error_state;
pub mod generated_names;
mod names;
mod state;
mod types;
mod values;
mod variance_bounds;

use crate::ast::{self, Body, ItemKind, Name};
use crate::diag::Diagnostic;
use crate::model::{
    Estimator, Input, Param, Period, Precision, SourceHash, Span, StateBlock, Type,
};

use names::{Global, Names};
use values::{constant, exact, fit_precision, positive_scalar};

/// A declaration seen in the first pass, checked in the second.
enum Decl<'a> {
    /// Index into the states (`None` for a duplicate, checked but dropped), defaults.
    State(Option<usize>, StateBlock, &'a Body),
    Param(usize, &'a ast::Expr),
    Measurement(&'a Name, Option<Type>, &'a str, &'a Body),
}

#[derive(Default)]
struct Header {
    name: Option<(String, Span)>,
    precision: Option<(Precision, Span)>,
    period: Option<Period>,
    /// The period's declaration was seen (even if its value is invalid).
    period_seen: Option<Span>,
}

/// Checks `file`; errors go to `diags`. Returns the estimator when the required
/// items are there (the caller rejects it if `diags` is not empty).
pub fn check(file: &ast::File, diags: &mut Vec<Diagnostic>) -> Option<Estimator> {
    let mut names = Names::default();
    for (_, name) in &file.broken {
        if let Some(n) = name {
            names.mark_broken(n);
        }
    }
    let mut header = Header::default();
    let mut states = Vec::new();
    let mut params = Vec::new();
    let mut inputs = Vec::new();
    let mut decls = Vec::new();
    let mut processes: Vec<(&Body, Span)> = Vec::new();
    let mut period_value = None;
    for item in &file.items {
        let doc = item.doc.clone();
        match &item.kind {
            ItemKind::Estimator(n) => match &header.name {
                Some((_, first)) => diags.push(duplicated("estimator", item.keyword, *first)),
                None => {
                    generated_names::check_estimator_name(n, diags);
                    header.name = Some((n.text.clone(), item.keyword));
                }
            },
            ItemKind::Precision(n) => precision(&mut header, n, item.keyword, diags),
            ItemKind::Period { name, value } => {
                if let Some(first) = header.period_seen {
                    diags.push(duplicated("period", item.keyword, first));
                    continue;
                }
                header.period_seen = Some(item.keyword);
                if names.declare(name, Global::Period, diags) {
                    // The value is checked once every name is known.
                    header.period = Some(Period {
                        name: name.text.clone(),
                        default: 0.0,
                    });
                    period_value = Some(value);
                }
            }
            ItemKind::State { name, ty, body } => {
                let ty = names::resolve_type(ty, diags);
                let declared = declare(
                    &mut names,
                    name,
                    ty,
                    |t| Global::State(states.len(), t),
                    diags,
                );
                if let Some(ty) = ty {
                    let block = default_state(name, ty, doc);
                    if declared {
                        decls.push(Decl::State(Some(states.len()), block.clone(), body));
                        states.push(block);
                    } else {
                        decls.push(Decl::State(None, block, body));
                    }
                }
            }
            ItemKind::Param { name, ty, value } => {
                let ty = names::resolve_type(ty, diags);
                if declare(
                    &mut names,
                    name,
                    ty,
                    |t| Global::Param(params.len(), t),
                    diags,
                ) {
                    if let Some(ty) = ty {
                        decls.push(Decl::Param(params.len(), value));
                        params.push(Param {
                            name: name.text.clone(),
                            doc,
                            ty,
                            default: vec![0.0; ty.len()],
                            span: name.span,
                        });
                    }
                }
            }
            ItemKind::Input { name, ty } => {
                let ty = names::resolve_type(ty, diags);
                if declare(
                    &mut names,
                    name,
                    ty,
                    |t| Global::Input(inputs.len(), t),
                    diags,
                ) {
                    if let Some(ty) = ty {
                        inputs.push(Input {
                            name: name.text.clone(),
                            doc,
                            ty,
                            span: name.span,
                        });
                    }
                }
            }
            ItemKind::Process(body) => {
                if let Some((_, first)) = processes.first() {
                    diags.push(duplicated("process", item.keyword, *first));
                }
                processes.push((body, item.keyword));
            }
            ItemKind::Measurement { name, ty, body } => {
                let ty = names::resolve_type(ty, diags);
                // A duplicate still has its body checked.
                names.declare(name, Global::Measurement, diags);
                decls.push(Decl::Measurement(name, ty, &item.doc, body));
            }
        }
    }
    if let (Some(period), Some(value)) = (&mut header.period, period_value) {
        match positive_scalar(value, "the period", &names, diags) {
            Some(v) => period.default = v,
            None => header.period = None,
        }
    }
    let mut measurements = Vec::new();
    for decl in decls {
        match decl {
            Decl::State(index, mut block, body) => {
                state::state_body(&mut block, body, &names, diags);
                if let Some(i) = index {
                    states[i] = block;
                }
            }
            Decl::Param(i, value) => {
                let p = &mut params[i];
                if let Some(v) = constant(value, &names, diags)
                    .and_then(|v| exact(v, p.ty, "the default value", value.span, diags))
                {
                    p.default = v;
                }
            }
            Decl::Measurement(name, ty, doc, body) => {
                measurements.extend(block::measurement(name, ty, doc, body, &names, diags))
            }
        }
    }
    let bodies: Vec<&Body> = processes.iter().map(|(b, _)| *b).collect();
    let process = block::process(&bodies, &names, diags);
    let broken = |kw: &str| file.broken.iter().any(|(k, _)| k == kw);
    if header.name.is_none() && !broken("estimator") {
        diags.push(missing("estimator", "estimator <name>;"));
    }
    if header.period_seen.is_none() && !broken("period") {
        diags.push(missing("period", "period <name> = <seconds>;"));
    }
    let mut offset = 0;
    for s in &mut states {
        s.offset = offset;
        offset += s.len();
    }
    let (name, _) = header.name?;
    let period = header.period?;
    let estimator = Estimator {
        name,
        doc: file.doc.clone(),
        precision: header.precision.map_or(Precision::F64, |(p, _)| p),
        period,
        states,
        params,
        inputs,
        process,
        measurements,
        source_hash: SourceHash::default(),
    };
    generated_names::check_clashes(&estimator, diags);
    error_state::check(&estimator, diags);
    elaborated::check(&estimator, diags);
    fit_precision(&estimator, diags);
    Some(estimator)
}

/// Declares a typed name; an invalid type leaves the name declared but broken.
fn declare(
    names: &mut Names,
    name: &Name,
    ty: Option<Type>,
    what: impl FnOnce(Type) -> Global,
    diags: &mut Vec<Diagnostic>,
) -> bool {
    let global = ty.map_or(Global::Broken, what);
    if !names.declare(name, global, diags) {
        return false;
    }
    if ty.is_none() {
        names.set(&name.text, Global::Broken);
    }
    true
}

fn precision(header: &mut Header, n: &Name, keyword: Span, diags: &mut Vec<Diagnostic>) {
    if let Some((_, first)) = header.precision {
        diags.push(duplicated("precision", keyword, first));
        return;
    }
    let p = match n.text.as_str() {
        "f32" => Precision::F32,
        "f64" => Precision::F64,
        other => {
            diags.push(
                Diagnostic::new(n.span, format!("unknown precision `{other}`"))
                    .label("expected `f32` or `f64`"),
            );
            return;
        }
    };
    header.precision = Some((p, keyword));
}

fn default_state(name: &Name, ty: Type, doc: String) -> StateBlock {
    let mut init = vec![0.0; ty.len()];
    if ty == Type::Quat {
        init[0] = 1.0;
    }
    StateBlock {
        name: name.text.clone(),
        doc,
        ty,
        offset: 0,
        init,
        init_var: vec![1.0; ty.len()],
        noise: None,
        renormalize: ty == Type::Quat,
        error_state: false,
        floor: None,
        ceiling: None,
        span: name.span,
    }
}

fn duplicated(keyword: &str, at: Span, first: Span) -> Diagnostic {
    Diagnostic::new(at, format!("duplicate `{keyword}`"))
        .label(format!("`{keyword}` may be given only once"))
        .secondary(first, "first given here")
}

fn missing(keyword: &str, example: &str) -> Diagnostic {
    Diagnostic::new(Span::default(), format!("missing `{keyword}`"))
        .label(format!("expected `{example}` in this file"))
}
