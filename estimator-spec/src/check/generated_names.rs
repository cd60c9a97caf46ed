//! The identifiers a spec claims in the generated Rust module, and the checks that make
//! every accepted spec generate a module that compiles:
//!
//! - every name that becomes an identifier (states, parameters, inputs, measurements,
//!   the period, row names) is ASCII and not a Rust keyword ([`check_identifier`]);
//! - no declared name is one the module itself declares (`Filter`, `Scalar`, `NAME`,
//!   `N_STATES`, ...) or a local the emitter declares next to the spec's symbols
//!   (`gain_u0`, `gain_k0`, ...);
//! - no two declarations claim the same generated identifier ([`check_clashes`]): the
//!   whole table is [`claims`], one function, which mirrors what
//!   `codegen/src/emit/rust.rs` names after the spec (keep the two in step).
//!
//! Symbols of the expressions (state elements, parameters, inputs, the period, noise and
//! covariance entries) are renamed apart by the emitter's `Namer` and need no check
//! here, except for the names it does not know about (listed in [`MODULE_ITEMS`] and
//! [`is_generated_local`]).

use std::collections::{HashMap, HashSet};

use crate::ast::Name;
use crate::diag::Diagnostic;
use crate::model::{Estimator, Span, Type};

/// Rust's strict and reserved keywords (2015 to 2024 editions) and `_`: never
/// identifiers.
const KEYWORDS: &[&str] = &[
    "_", "abstract", "as", "async", "await", "become", "box", "break", "const", "continue",
    "crate", "do", "dyn", "else", "enum", "extern", "false", "final", "fn", "for", "gen", "if",
    "impl", "in", "let", "loop", "macro", "match", "mod", "move", "mut", "override", "priv", "pub",
    "ref", "return", "self", "Self", "static", "struct", "super", "trait", "true", "try", "type",
    "typeof", "unsafe", "unsized", "use", "virtual", "where", "while", "yield",
];

/// Items the generated module declares at its top level, and crates it names: a state,
/// parameter or input of one of these names would be a local that a constant pattern
/// or a path resolves to instead.
pub const MODULE_ITEMS: &[&str] = &[
    "NAME",
    "Scalar",
    "N_STATES",
    "N_COV",
    "N_ROWS",
    "N_PARAMS",
    "N_INPUTS",
    "STATE_NAMES",
    "ROW_NAMES",
    "MEASUREMENT_NAMES",
    "MEASUREMENT_ROWS",
    "COV_ROW",
    "COV_COL",
    "ROW_END",
    "idx",
    "State",
    "Covariance",
    "Params",
    "Inputs",
    "Row",
    "Reject",
    "StateMask",
    "RowMask",
    "Schedule",
    "Innovation",
    "Filter",
    "fpu_sqrtf",
    "core",
    "libm",
];

/// Methods of `Filter` that are not named after the spec.
const FILTER_METHODS: &[&str] = &[
    "new",
    "predict",
    "update_row",
    "update_measurement",
    "renormalize",
    "correct_masked",
];

/// Associated items of `Row` besides its variants.
const ROW_ITEMS: &[&str] = &["ALL"];

/// Locals the fused vector updates declare around the symbols' locals (`gain_u0`,
/// `gain_k1`, ...), which the emitter's `Namer` does not rename the symbols away from.
fn is_generated_local(name: &str) -> bool {
    ["gain_u", "gain_k"].iter().any(|prefix| {
        name.strip_prefix(prefix)
            .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
    })
}

/// What kind of generated identifier a claim is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Space {
    /// A field of `Params` (also a name of `Params::FIELDS`).
    ParamsField,
    /// A method of `Filter`.
    FilterMethod,
    /// A variant (or associated item) of `Row`.
    RowVariant,
    /// A constant of the `idx` module.
    IndexConst,
    /// A state element name (`STATE_NAMES`, the columns of estimate files).
    StateElement,
    /// A measurement row name (`ROW_NAMES`).
    RowName,
    /// A column of the estimate files `estc run` writes: `t`, each state element and
    /// `var_<element>`.
    EstimateColumn,
}

impl Space {
    fn describe(self, ident: &str) -> String {
        match self {
            Space::ParamsField => format!("the parameter field `Params::{ident}`"),
            Space::FilterMethod => format!("the method `Filter::{ident}`"),
            Space::RowVariant => format!("the row variant `Row::{ident}`"),
            Space::IndexConst => format!("the index constant `idx::{ident}`"),
            Space::StateElement => format!("the state element name `{ident}`"),
            Space::RowName => format!("the row name `{ident}`"),
            Space::EstimateColumn => format!("the estimate column `{ident}`"),
        }
    }
}

/// Who claims an identifier: a declaration (with its span) or the module itself.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Owner {
    /// e.g. "state `x`", "row `x` of measurement `m`".
    pub what: String,
    /// `None` for the generated module's own names.
    pub span: Option<Span>,
}

/// One generated identifier and the index of its owner.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Claim {
    pub space: Space,
    pub ident: String,
    pub owner: usize,
}

/// Every generated identifier named after `spec`, with its owners in declaration order
/// (the generated module's own names first, owner 0). Mirrors the emitter:
/// - states: `idx::<BLOCK>`, `idx::<BLOCK>_LEN`, `idx::<BLOCK>_<i>` (non-scalar), the
///   element names `<block>_<i>` (a scalar block: its name), and `Params::q_<block>`
///   when the block has process noise, `Params::floor_<block>` / `Params::ceiling_<block>`
///   when it has a variance floor / ceiling; the estimate columns `<element>` and
///   `var_<element>` (`t` is the time column);
/// - parameters: `Params::<name>`, and the module's `Params::prediction_limit` when the
///   process has a prediction limit;
/// - measurements: `Params::r_<m>`, `Params::gate_<m>`, `Params::bound_<m>`, and `Filter::update_<m>` when it
///   has more than one row;
/// - rows (`<m>_<row>`, a scalar measurement's row is `<m>`): `Filter::update_<row>`,
///   `Row::<CamelRow>` and the row name itself.
pub fn claims(spec: &Estimator) -> (Vec<Owner>, Vec<Claim>) {
    let mut table = Table::default();
    let module = table.owner("the generated module".to_string(), None);
    for m in FILTER_METHODS {
        table.claim(Space::FilterMethod, m.to_string(), module);
    }
    for item in ROW_ITEMS {
        table.claim(Space::RowVariant, item.to_string(), module);
    }
    table.claim(Space::EstimateColumn, "t".to_string(), module);
    if spec.process.prediction_limit.is_some() {
        table.claim(Space::ParamsField, "prediction_limit".to_string(), module);
    }
    let mut decls: Vec<(Span, Decl)> = Vec::new();
    decls.extend(spec.states.iter().map(|s| (s.span, Decl::State(s))));
    decls.extend(spec.params.iter().map(|p| (p.span, Decl::Param(&p.name))));
    decls.extend(
        spec.measurements
            .iter()
            .map(|m| (m.span, Decl::Measurement(m))),
    );
    decls.sort_by_key(|(span, _)| span.start);
    for (span, decl) in decls {
        decl.claim(span, &mut table);
    }
    (table.owners, table.claims)
}

enum Decl<'a> {
    State(&'a crate::model::StateBlock),
    Param(&'a str),
    Measurement(&'a crate::model::Measurement),
}

impl Decl<'_> {
    fn claim(&self, span: Span, t: &mut Table) {
        match self {
            Decl::State(s) => state_claims(s, span, t),
            Decl::Param(name) => {
                let o = t.owner(format!("parameter `{name}`"), Some(span));
                t.claim(Space::ParamsField, name.to_string(), o);
            }
            Decl::Measurement(m) => measurement_claims(m, span, t),
        }
    }
}

fn state_claims(s: &crate::model::StateBlock, span: Span, t: &mut Table) {
    let o = t.owner(format!("state `{}`", s.name), Some(span));
    let upper = s.name.to_uppercase();
    t.claim(Space::IndexConst, upper.clone(), o);
    t.claim(Space::IndexConst, format!("{upper}_LEN"), o);
    for i in 0..s.len() {
        if s.ty != Type::Scalar {
            t.claim(Space::IndexConst, format!("{upper}_{i}"), o);
        }
        let element = s.element_name(i);
        t.claim(Space::StateElement, element.clone(), o);
        t.claim(Space::EstimateColumn, element.clone(), o);
        t.claim(Space::EstimateColumn, format!("var_{element}"), o);
    }
    if s.noise.is_some() {
        t.claim(Space::ParamsField, format!("q_{}", s.name), o);
    }
    if s.floor.is_some() {
        t.claim(Space::ParamsField, format!("floor_{}", s.name), o);
    }
    if s.ceiling.is_some() {
        t.claim(Space::ParamsField, format!("ceiling_{}", s.name), o);
    }
}

fn measurement_claims(m: &crate::model::Measurement, span: Span, t: &mut Table) {
    let o = t.owner(format!("measurement `{}`", m.name), Some(span));
    t.claim(Space::ParamsField, format!("r_{}", m.name), o);
    t.claim(Space::ParamsField, format!("gate_{}", m.name), o);
    t.claim(Space::ParamsField, format!("bound_{}", m.name), o);
    if m.rows.len() > 1 {
        t.claim(Space::FilterMethod, format!("update_{}", m.name), o);
    }
    for row in &m.rows {
        let (name, what) = if row.is_empty() {
            (m.name.clone(), format!("measurement `{}`", m.name))
        } else {
            let what = format!("row `{row}` of measurement `{}`", m.name);
            (format!("{}_{row}", m.name), what)
        };
        let o = t.owner(what, Some(span));
        t.claim(Space::FilterMethod, format!("update_{name}"), o);
        t.claim(Space::RowVariant, camel(&name), o);
        t.claim(Space::RowName, name, o);
    }
}

#[derive(Default)]
struct Table {
    owners: Vec<Owner>,
    claims: Vec<Claim>,
}

impl Table {
    fn owner(&mut self, what: String, span: Option<Span>) -> usize {
        self.owners.push(Owner { what, span });
        self.owners.len() - 1
    }

    fn claim(&mut self, space: Space, ident: String, owner: usize) {
        self.claims.push(Claim {
            space,
            ident,
            owner,
        });
    }
}

/// The emitter's `Row` variant of a row name: `_` dropped, the letter after it and the
/// first one upper-cased, `R` in front of a leading digit.
pub fn camel(name: &str) -> String {
    let mut out = String::new();
    let mut upper = true;
    for c in name.chars() {
        if c == '_' {
            upper = true;
        } else if upper {
            out.extend(c.to_uppercase());
            upper = false;
        } else {
            out.push(c);
        }
    }
    if out.is_empty() || out.starts_with(|c: char| c.is_ascii_digit()) {
        out.insert(0, 'R');
    }
    out
}

/// Reports every generated identifier claimed twice: one diagnostic per pair of
/// declarations, at the later one, naming both.
pub fn check_clashes(spec: &Estimator, diags: &mut Vec<Diagnostic>) {
    let (owners, claims) = claims(spec);
    let mut first: HashMap<(Space, &str), usize> = HashMap::new();
    let mut reported: HashSet<(usize, usize)> = HashSet::new();
    for c in &claims {
        let Some(&earlier) = first.get(&(c.space, c.ident.as_str())) else {
            first.insert((c.space, c.ident.as_str()), c.owner);
            continue;
        };
        if earlier != c.owner && reported.insert((earlier, c.owner)) {
            diags.push(clash(&owners[earlier], &owners[c.owner], c));
        }
    }
}

fn clash(first: &Owner, later: &Owner, c: &Claim) -> Diagnostic {
    let what = c.space.describe(&c.ident);
    let message = match first.span {
        Some(_) => format!(
            "{} clashes with {} in the generated code",
            later.what, first.what
        ),
        None => format!("{} clashes with a name of the generated module", later.what),
    };
    let mut d =
        Diagnostic::new(later.span.unwrap_or_default(), message).label(format!("generates {what}"));
    d = match first.span {
        Some(span) => d.secondary(span, format!("{} generates it too", first.what)),
        None => d.note(format!("the generated module always declares {what}")),
    };
    d.note("expected names whose generated identifiers differ: rename one of them")
}

/// Reports an estimator name that cannot name the generated modules: it must be a
/// usable identifier, and not `f32` or `f64`, the modules of the `generated` crate that
/// hold every filter in each precision.
pub fn check_estimator_name(name: &Name, diags: &mut Vec<Diagnostic>) {
    if !check_identifier(name, diags) {
        return;
    }
    if ["f32", "f64"].contains(&name.text.as_str()) {
        diags.push(
            Diagnostic::new(
                name.span,
                format!("`{}` cannot be used as a name", name.text),
            )
            .label("the generated crate has modules `f32` and `f64` for the precisions")
            .note("expected another estimator name"),
        );
    }
}

/// Reports a name that cannot become a Rust identifier of the generated code: not
/// ASCII, a Rust keyword, or a name the generated module declares itself. Returns
/// whether it is usable.
pub fn check_identifier(name: &Name, diags: &mut Vec<Diagnostic>) -> bool {
    let text = name.text.as_str();
    let problem = if !text.is_ascii() {
        "only ASCII letters, digits and `_` can be used in names".to_string()
    } else if KEYWORDS.contains(&text) {
        format!("`{text}` is a Rust keyword")
    } else if MODULE_ITEMS.contains(&text) {
        format!("the generated module declares `{text}` itself")
    } else if is_generated_local(text) {
        format!("the generated code uses `{text}` for its own variables")
    } else {
        return true;
    };
    diags.push(
        Diagnostic::new(name.span, format!("`{text}` cannot be used as a name"))
        .label(problem)
        .note("names become Rust identifiers of the generated code: expected an ASCII name that is not a Rust keyword nor one of the generated module's own names"),
    );
    false
}

#[cfg(test)]
mod tests {
    use super::{camel, is_generated_local};

    #[test]
    fn camel_case_follows_the_emitter() {
        assert_eq!(camel("gyro_x"), "GyroX");
        assert_eq!(camel("m_aB"), "MAB");
        assert_eq!(camel("m__a_b"), "MAB");
        assert_eq!(camel("a_l_l"), "ALL");
        assert_eq!(camel("0"), "R0");
    }

    #[test]
    fn generated_locals_are_numbered() {
        assert!(is_generated_local("gain_u0"));
        assert!(is_generated_local("gain_k12"));
        assert!(!is_generated_local("gain_u"));
        assert!(!is_generated_local("gain_u0x"));
    }
}
