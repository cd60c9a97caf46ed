//! Identifier assignment for emitted code: every symbol of the DAG gets a valid, unique
//! Rust identifier, deterministically. Symbols of the model (states, parameters, inputs,
//! the period, covariance slots, noises) are unique across the module; symbols that the
//! lowering creates per function (`h`, `s`, `u3`, `H9`, `F9_13`, ...) only need to avoid
//! the module-wide names and the emitter's own locals.

use std::collections::BTreeSet;

use proc_macro2::{Ident, Span};

use crate::lower::LoweredFilter;
use crate::sym::SymbolId;

/// Names the emitter itself uses inside function bodies.
const RESERVED: &[&str] = &[
    "y",
    "gate",
    "nu",
    "inv_s",
    "nu_over_s",
    "inputs",
    "self",
    "Self",
    "Scalar",
    "Some",
    "None",
    "Ok",
    "Err",
    "Result",
    "Option",
    "libm",
];

const KEYWORDS: &[&str] = &[
    "as", "async", "await", "break", "const", "continue", "crate", "dyn", "else", "enum", "extern",
    "false", "fn", "for", "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut", "pub",
    "ref", "return", "static", "struct", "super", "trait", "true", "type", "unsafe", "use",
    "where", "while", "abstract", "become", "box", "do", "final", "macro", "override", "priv",
    "typeof", "unsized", "virtual", "yield", "try", "gen", "_",
];

/// Whether `name` could clash with the emitter's generated locals (`t12`, `k3`, `norm9`,
/// `x_new`, `q_0_unit`), keywords or reserved names.
fn is_reserved(name: &str) -> bool {
    let numbered = |prefix: &str| {
        name.strip_prefix(prefix)
            .is_some_and(|rest| !rest.is_empty() && rest.bytes().all(|b| b.is_ascii_digit()))
    };
    RESERVED.contains(&name)
        || KEYWORDS.contains(&name)
        || numbered("t")
        || numbered("k")
        || numbered("v")
        || numbered("norm")
        || numbered("inv_norm")
        || name.ends_with("_new")
        || name.ends_with("_unit")
}

fn sanitize(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() || s.starts_with(|c: char| c.is_ascii_digit()) {
        s.insert(0, 'v');
    }
    s
}

/// The identifier table of one lowered filter.
pub struct Namer {
    names: Vec<String>,
}

impl Namer {
    pub fn new(lf: &LoweredFilter) -> Self {
        let graph = &lf.model.graph;
        let count = graph.symbol_count();
        let mut taken: BTreeSet<String> = BTreeSet::new();
        let mut names = Vec::with_capacity(count);
        for k in 0..count {
            let base = sanitize(graph.symbol_name(SymbolId(k as u32)));
            let global = k < lf.global_symbols;
            let mut name = base.clone();
            let mut n = 1;
            while is_reserved(&name) || taken.contains(&name) {
                n += 1;
                name = format!("{base}_{n}");
            }
            if global {
                taken.insert(name.clone());
            }
            names.push(name);
        }
        Namer { names }
    }

    pub fn ident(&self, s: SymbolId) -> Ident {
        let name = self
            .names
            .get(s.index())
            .map_or("invalid_symbol", String::as_str);
        Ident::new(name, Span::call_site())
    }
}
