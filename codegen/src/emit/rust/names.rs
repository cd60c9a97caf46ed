//! Identifiers: every symbol of the DAG gets a valid, unique Rust identifier,
//! deterministically, and every IR local a name from its [`LocalName`]. Symbols of the
//! model (states, parameters, inputs, the period, covariance slots, noises) are unique
//! across the module; symbols that the lowering creates per function (`h`, `s`, `u3`,
//! `H9`, `F9_13`, ...) only need to avoid the module-wide names and the IR's own names
//! (`t3_12`, `k4`, `gain_u1_2`, `nu`, …), which no symbol can take.

use std::collections::BTreeSet;

use crate::ir::LocalName;
use crate::lower::LoweredFilter;
use crate::sym::SymbolId;

/// Names the printer itself uses inside function bodies.
const RESERVED: &[&str] = &[
    "y",
    "dt",
    "gate",
    "gate_s",
    "nu",
    "nu2",
    "inv_s",
    "nu_over_s",
    "inputs",
    "results",
    "estimator_core",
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

/// The prefixes of the IR's numbered names ([`LocalName::Indexed`], [`LocalName::Temp`]…).
const NUMBERED: &[&str] = &[
    "t",
    "k",
    "v",
    "y",
    "c",
    "dx",
    "sq",
    "sum_sq",
    "norm",
    "recip_norm",
    "inv_norm",
    "gain_u",
    "gain_k",
    "pending",
    "hv",
    "partial",
    "uk",
    "result",
    "row",
    "row_half_dtheta",
    "sum_half_dtheta",
    "pvk",
    "pvar",
];

/// Whether `name` could clash with a printed local (`t3_12`, `k3`, `norm9`, `x_new`,
/// `q_0_unit`), a keyword or a reserved name.
fn is_reserved(name: &str) -> bool {
    let numbered = |prefix: &str| {
        name.strip_prefix(prefix).is_some_and(|rest| {
            rest.starts_with(|c: char| c.is_ascii_digit())
                && rest.bytes().all(|b| b.is_ascii_digit() || b == b'_')
        })
    };
    RESERVED.contains(&name)
        || KEYWORDS.contains(&name)
        || NUMBERED.iter().any(|p| numbered(p))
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
            // `_s<n>` ends every reserved pattern (`t1_s2` is no temporary's name).
            while is_reserved(&name) || taken.contains(&name) {
                n += 1;
                name = format!("{base}_s{n}");
            }
            if global {
                taken.insert(name.clone());
            }
            names.push(name);
        }
        Namer { names }
    }

    /// The symbol's identifier.
    pub fn symbol(&self, s: SymbolId) -> &str {
        self.names
            .get(s.index())
            .map_or("invalid_symbol", String::as_str)
    }

    /// A local's identifier; `state` and `cov` give the symbols of state elements and
    /// covariance slots (for `q_0_new`, `P3_7_new`).
    pub fn local(&self, name: &LocalName, lf: &LoweredFilter) -> String {
        let sym = |e| {
            lf.model
                .graph
                .symbol_id(e)
                .map_or("invalid", |s| self.symbol(s))
        };
        match name {
            LocalName::Symbol(s) => self.symbol(*s).to_owned(),
            LocalName::Temp { step, k } => format!("t{step}_{k}"),
            LocalName::NewState(i) => format!("{}_new", sym(lf.model.symbols.states[*i])),
            LocalName::Unit(i) => format!("{}_unit", sym(lf.model.symbols.states[*i])),
            LocalName::NewCov(k) => format!("{}_new", sym(lf.cov_symbols[*k])),
            LocalName::Indexed(n, i) => format!("{n}{i}"),
            LocalName::Indexed2(n, i, j) => format!("{n}{i}_{j}"),
            LocalName::Fixed(n) => (*n).to_owned(),
        }
    }
}
