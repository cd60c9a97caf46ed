//! The global namespace of a spec: declared names with what they denote, duplicate and
//! reserved-word detection, type names, and near-miss suggestions for unknown names.

use std::collections::{HashMap, HashSet};

use crate::ast::Name;
use crate::diag::Diagnostic;
use crate::model::{Builtin, Span, Type};
use crate::parse::ITEM_KEYWORDS;

use super::generated_names::check_identifier;

/// Every built-in function.
pub const BUILTINS: [Builtin; 13] = [
    Builtin::Dcm,
    Builtin::Omega,
    Builtin::Skew,
    Builtin::Dot,
    Builtin::Cross,
    Builtin::Norm,
    Builtin::Transpose,
    Builtin::Sqrt,
    Builtin::Sin,
    Builtin::Cos,
    Builtin::Tan,
    Builtin::Exp,
    Builtin::Ln,
];

/// Words that cannot be names (besides built-ins and `pi`).
const RESERVED: [&str; 3] = ["let", "true", "false"];

use crate::limits::{MAX_SUGGESTION_LEN, MAX_TYPE_LEN};

pub fn builtin(name: &str) -> Option<Builtin> {
    BUILTINS.into_iter().find(|b| b.name() == name)
}

/// What a global name denotes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Global {
    State(usize, Type),
    Param(usize, Type),
    Input(usize, Type),
    Period,
    Measurement,
    /// Declared by an item that failed to parse or check: uses are not reported again.
    Broken,
}

impl Global {
    pub fn describe(self) -> &'static str {
        match self {
            Global::State(..) => "a state block",
            Global::Param(..) => "a parameter",
            Global::Input(..) => "an input",
            Global::Period => "the sample period",
            Global::Measurement => "a measurement",
            Global::Broken => "an invalid declaration",
        }
    }
}

#[derive(Default)]
pub struct Names {
    map: HashMap<String, (Global, Span)>,
    /// Names of items that failed to parse (no span known).
    broken: HashSet<String>,
}

impl Names {
    pub fn mark_broken(&mut self, name: &str) {
        self.broken.insert(name.to_string());
    }

    pub fn is_broken(&self, name: &str) -> bool {
        self.broken.contains(name) || matches!(self.get(name), Some((Global::Broken, _)))
    }

    pub fn get(&self, name: &str) -> Option<(Global, Span)> {
        self.map.get(name).copied()
    }

    /// Declares `name`; reports and returns false if it is taken, reserved or a built-in.
    pub fn declare(&mut self, name: &Name, what: Global, diags: &mut Vec<Diagnostic>) -> bool {
        if !check_free(name, diags) {
            return false;
        }
        // Reported, but declared: its uses are fine.
        check_identifier(name, diags);
        if let Some((_, first)) = self.map.get(&name.text) {
            diags.push(duplicate(name, *first));
            return false;
        }
        self.map.insert(name.text.clone(), (what, name.span));
        true
    }

    /// Replaces what a declared name denotes (e.g. once its item turns out invalid).
    pub fn set(&mut self, name: &str, what: Global) {
        if let Some(entry) = self.map.get_mut(name) {
            entry.0 = what;
        }
    }

    /// Declared names, for suggestions.
    pub fn all(&self) -> impl Iterator<Item = &str> {
        self.map.keys().map(String::as_str)
    }
}

/// The "duplicate name" diagnostic.
pub fn duplicate(name: &Name, first: Span) -> Diagnostic {
    Diagnostic::new(name.span, format!("duplicate name `{}`", name.text))
        .label("defined again here")
        .secondary(first, "first defined here")
        .note("states, parameters, inputs, the period, measurements and `let`s share one namespace")
}

/// Reports and returns false when `name` is a reserved word, a built-in or `pi`.
pub fn check_free(name: &Name, diags: &mut Vec<Diagnostic>) -> bool {
    let text = name.text.as_str();
    let problem = if ITEM_KEYWORDS.contains(&text) || RESERVED.contains(&text) {
        Some(format!("`{text}` is a reserved word"))
    } else if text == "pi" {
        Some("`pi` is the built-in constant π".to_string())
    } else if builtin(text).is_some() {
        Some(format!("`{text}` is a built-in function"))
    } else {
        None
    };
    match problem {
        Some(p) => {
            diags.push(
                Diagnostic::new(name.span, format!("`{text}` cannot be used as a name"))
                    .label(p)
                    .note("expected a name that is not a keyword, a built-in function or `pi`"),
            );
            false
        }
        None => true,
    }
}

/// Resolves a type name: `scalar`, `quat`, `vecN`, `matN`, `matNxM` (N, M ≥ 1).
pub fn resolve_type(name: &Name, diags: &mut Vec<Diagnostic>) -> Option<Type> {
    let text = name.text.as_str();
    let ty = match text {
        "scalar" => Some(Type::Scalar),
        "quat" => Some(Type::Quat),
        _ => {
            if let Some(n) = text.strip_prefix("vec") {
                dim(n).map(Type::Vector)
            } else if let Some(rest) = text.strip_prefix("mat") {
                match rest.split_once('x') {
                    Some((r, c)) => dim(r).zip(dim(c)).map(|(r, c)| Type::Matrix(r, c)),
                    None => dim(rest).map(|n| Type::Matrix(n, n)),
                }
            } else {
                None
            }
        }
    };
    let Some(ty) = ty else {
        diags.push(
            Diagnostic::new(name.span, format!("unknown type `{text}`"))
                .label("not a type")
                .note("expected `scalar`, `vecN`, `quat`, `matN` or `matNxM`, with N, M ≥ 1"),
        );
        return None;
    };
    let len = match ty {
        Type::Matrix(r, c) => r.checked_mul(c),
        t => Some(t.len()),
    };
    if len.is_none_or(|n| n > MAX_TYPE_LEN) {
        diags.push(
            Diagnostic::new(name.span, format!("type `{text}` is too large"))
                .label(format!("expected at most {MAX_TYPE_LEN} elements")),
        );
        return None;
    }
    Some(ty)
}

/// A dimension: decimal digits without a leading zero, at least 1.
fn dim(s: &str) -> Option<usize> {
    if s.is_empty() || s.starts_with('0') || !s.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    s.parse().ok()
}

/// The candidate closest to `name` (edit distance ≤ 2, less than its length), if any.
pub fn suggest<'a>(name: &str, candidates: impl Iterator<Item = &'a str>) -> Option<String> {
    let limit = match name.chars().count() {
        0 | 1 => return None,
        n if n > MAX_SUGGESTION_LEN => return None,
        2 | 3 => 1,
        _ => 2,
    };
    let mut best: Option<(usize, &str)> = None;
    let len = name.chars().count();
    for c in candidates {
        // The distance is at least the difference in length.
        let far = c.len().abs_diff(len) > limit && c.chars().count().abs_diff(len) > limit;
        if far || c.len() > 4 * MAX_SUGGESTION_LEN {
            continue;
        }
        let d = distance(name, c);
        if d <= limit && best.is_none_or(|(bd, bc)| (d, c) < (bd, bc)) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c.to_string())
}

fn distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != *cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// `quat (vec4)` for a quaternion, else the type itself.
pub fn describe_type(ty: Type) -> String {
    if ty == Type::Quat {
        format!("{ty} ({})", ty.shape())
    } else {
        ty.to_string()
    }
}
