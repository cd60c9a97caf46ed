//! C identifiers: every file-scope name of the header and the source starts with the
//! prefix (`tracking_` for types and functions, `TRACKING_` for macros and enumeration
//! constants), so several filters link into one program; locals are the Rust printer's
//! names ([`crate::emit::rust::names::Namer`]), renamed where C reserves them (keywords,
//! the names `<math.h>`, `<stdint.h>` and `<stdbool.h>` declare, the printer's own
//! parameters) or where they would hide a file-scope name, then made unique per function.

use std::collections::HashSet;

use crate::emit::rust::names::Namer;
use crate::ir::{FilterIr, Function, Reject};
use crate::lower::LoweredFilter;

/// C99's keywords.
const KEYWORDS: &[&str] = &[
    "auto",
    "break",
    "case",
    "char",
    "const",
    "continue",
    "default",
    "do",
    "double",
    "else",
    "enum",
    "extern",
    "float",
    "for",
    "goto",
    "if",
    "inline",
    "int",
    "long",
    "register",
    "restrict",
    "return",
    "short",
    "signed",
    "sizeof",
    "static",
    "struct",
    "switch",
    "typedef",
    "union",
    "unsigned",
    "void",
    "volatile",
    "while",
    "_Bool",
    "_Complex",
    "_Imaginary",
];

/// Names the three included headers declare or define (functions, macros, types) that a
/// local or a field could collide with.
const HEADER_NAMES: &[&str] = &[
    // <stdbool.h>
    "bool",
    "true",
    "false",
    // <stdint.h>
    "int8_t",
    "int16_t",
    "int32_t",
    "int64_t",
    "uint8_t",
    "uint16_t",
    "uint32_t",
    "uint64_t",
    "intptr_t",
    "uintptr_t",
    "intmax_t",
    "uintmax_t",
    // <math.h>: macros
    "isfinite",
    "isnan",
    "isinf",
    "isnormal",
    "signbit",
    "fpclassify",
    "isgreater",
    "isgreaterequal",
    "isless",
    "islessequal",
    "islessgreater",
    "isunordered",
    "INFINITY",
    "NAN",
    "HUGE_VAL",
    "HUGE_VALF",
    "HUGE_VALL",
    "MATH_ERRNO",
    "MATH_ERREXCEPT",
    "math_errhandling",
    "float_t",
    "double_t",
    // <math.h>: functions the printer calls, and their relatives
    "sqrt",
    "sqrtf",
    "sin",
    "sinf",
    "cos",
    "cosf",
    "tan",
    "tanf",
    "exp",
    "expf",
    "log",
    "logf",
    "fabs",
    "fabsf",
    "pow",
    "powf",
    "floor",
    "ceil",
    "fmod",
    "atan2",
    "asin",
    "acos",
    "atan",
    "sinh",
    "cosh",
    "tanh",
    "hypot",
    "cbrt",
    "round",
    "trunc",
    "fma",
    "fmaf",
    "fmin",
    "fmax",
    "y0",
    "y1",
    "yn",
    "j0",
    "j1",
    "jn",
    "gamma",
    "lgamma",
    "tgamma",
    "erf",
    "erfc",
    "log10",
    "log2",
    "exp2",
    "expm1",
    "log1p",
    "ldexp",
    "frexp",
    "modf",
    "nan",
    "nanf",
    "errno",
];

/// The parameters of the printed functions, which no local may hide.
const PARAMETERS: &[&str] = &["f", "y", "dt", "inputs", "innovation", "result"];

/// Identifiers C reserves for the implementation (`__x`, `_X`).
fn implementation_reserved(name: &str) -> bool {
    name.starts_with("__")
        || name
            .strip_prefix('_')
            .is_some_and(|rest| rest.starts_with(|c: char| c.is_ascii_uppercase()))
}

/// Whether `name` may not name a struct field (a keyword, a macro or type of the included
/// headers, an identifier C reserves for the implementation).
pub(super) fn is_reserved_field(name: &str) -> bool {
    KEYWORDS.contains(&name) || HEADER_NAMES.contains(&name) || implementation_reserved(name)
}

fn is_reserved_local(name: &str) -> bool {
    is_reserved_field(name) || PARAMETERS.contains(&name)
}

/// The names of one printed filter: its prefix and every file-scope identifier.
pub(super) struct CNames {
    /// `tracking` (types and functions: `tracking_filter`, `tracking_predict`).
    pub lower: String,
    /// `TRACKING` (macros and enumeration constants: `TRACKING_N_STATES`).
    pub upper: String,
    namer: Namer,
}

impl CNames {
    pub(super) fn new(lf: &LoweredFilter, prefix: &str) -> Self {
        CNames {
            lower: prefix.to_owned(),
            upper: prefix.to_ascii_uppercase(),
            namer: Namer::new(lf),
        }
    }

    /// `tracking_<what>`: a type, a function or a file-scope table.
    pub(super) fn item(&self, what: &str) -> String {
        format!("{}_{what}", self.lower)
    }

    /// `TRACKING_<WHAT>`: a macro or an enumeration constant.
    pub(super) fn constant(&self, what: &str) -> String {
        format!("{}_{}", self.upper, what.to_ascii_uppercase())
    }

    pub(super) fn scalar(&self) -> String {
        self.item("scalar")
    }

    /// The function printing IR function `f` (`tracking_update_gyro_x`).
    pub(super) fn function(&self, f: &Function) -> String {
        self.item(&f.name)
    }

    /// The enumeration constant of row `row` (`TRACKING_ROW_GYRO_X`).
    pub(super) fn row(&self, lf: &LoweredFilter, row: usize) -> String {
        let name = lf.rows.get(row).map_or("invalid", |r| r.name.as_str());
        self.constant(&format!("row_{name}"))
    }

    /// The enumeration constant of a reject reason (`TRACKING_REJECT_GATE`).
    pub(super) fn reject(&self, r: Reject) -> String {
        let what = match r {
            Reject::NonFiniteMeasurement => "non_finite_measurement",
            Reject::OutOfRange => "out_of_range",
            Reject::NonPositiveVariance => "non_positive_variance",
            Reject::Gate => "gate",
            Reject::Disabled => "disabled",
            Reject::NegativeVariance => "negative_variance",
        };
        self.constant(&format!("reject_{what}"))
    }

    pub(super) fn accepted(&self) -> String {
        self.constant("accepted")
    }

    /// The C names of `f`'s locals: the Rust printer's, renamed where C reserves them or
    /// where they start with the prefix, then unique within the function.
    pub(super) fn locals(&self, lf: &LoweredFilter, f: &Function) -> Vec<String> {
        let lower = format!("{}_", self.lower);
        let upper = format!("{}_", self.upper);
        let bases: Vec<String> = f
            .locals
            .iter()
            .map(|n| {
                let mut name = self.namer.local(n, lf);
                if name.starts_with(&lower) || name.starts_with(&upper) {
                    name = format!("v_{name}");
                }
                while is_reserved_local(&name) {
                    name.push_str("_v");
                }
                name
            })
            .collect();
        unique(bases)
    }
}

/// One identifier per local, unique in the function (`P3_7` reloaded is `P3_7_2`).
fn unique(bases: Vec<String>) -> Vec<String> {
    let all: HashSet<String> = bases.iter().cloned().collect();
    let mut taken: HashSet<String> = HashSet::new();
    bases
        .into_iter()
        .map(|base| {
            let mut name = base.clone();
            let mut n = 1;
            while taken.contains(&name) || (n > 1 && all.contains(&name)) {
                n += 1;
                name = format!("{base}_{n}");
            }
            taken.insert(name.clone());
            name
        })
        .collect()
}

/// Every name the spec gives a struct field or a file-scope identifier must be one C
/// accepts there, and no two file-scope identifiers may be the same: the first problem,
/// in words.
pub(super) fn check(lf: &LoweredFilter, ir: &FilterIr, names: &CNames) -> Result<(), String> {
    let spec = &lf.spec;
    let fields = spec
        .params
        .iter()
        .map(|p| ("parameter", p.name.as_str()))
        .chain(spec.inputs.iter().map(|u| ("input", u.name.as_str())));
    for (what, name) in fields {
        if is_reserved_field(name) {
            return Err(format!(
                "the {what} `{name}` cannot be a C struct field (`{name}` is a C keyword or a \
                 name of <math.h>, <stdint.h> or <stdbool.h>); rename it for the C backend"
            ));
        }
    }
    let prefix_ok = names
        .lower
        .chars()
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic())
        && names
            .lower
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_');
    if !prefix_ok {
        return Err(format!(
            "`{}` is no C identifier prefix (ASCII letters, digits and `_`, starting with a letter)",
            names.lower
        ));
    }
    let mut seen: HashSet<String> = HashSet::new();
    let functions = ir.functions().map(|f| names.function(f));
    let rows = (0..lf.rows.len()).map(|r| names.row(lf, r));
    let states = spec
        .states
        .iter()
        .map(|s| names.constant(&format!("idx_{}", s.name)));
    for name in functions.chain(rows).chain(states) {
        if !seen.insert(name.clone()) {
            return Err(format!(
                "two names of `{}` generate the same C identifier `{name}` (rows and states are \
                 upper-cased in C constants); rename one for the C backend",
                spec.name
            ));
        }
    }
    Ok(())
}
