//! Readable infix printing with minimal parentheses.
//!
//! Sums print their terms in canonical order with the constant last, using subtraction
//! for negative coefficients (`x - 2*y + 1`); products print the coefficient first, then
//! the positive powers, then one division by the negative powers (`2*a*b^2/(c*d)`);
//! functions print as calls (`sin(x)`). Shared sub-expressions are printed in full at
//! each use (see [`crate::sym::cse::Program::to_infix_lines`] for the shared form).

use super::graph::{ExprId, Graph, Node};

/// Operator precedence of a printed expression: higher binds tighter.
const SUM: u8 = 1;
const PRODUCT: u8 = 2;
const POWER: u8 = 3;
const ATOM: u8 = 4;

/// Formats a constant: integers without a fraction, other values in Rust's shortest
/// round-trip form (`0.5`, `1e-10`).
pub fn fmt_real(v: f64) -> String {
    if v.is_finite() && v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{v}")
    } else {
        format!("{v:?}")
    }
}

fn paren(s: (String, u8), min: u8) -> String {
    if s.1 < min {
        format!("({})", s.0)
    } else {
        s.0
    }
}

impl Graph {
    /// `e` as readable infix text, symbols by name.
    pub fn to_infix(&self, e: ExprId) -> String {
        self.infix(e).0
    }

    fn power(&self, b: ExprId, p: i32) -> String {
        if p == 1 {
            paren(self.infix(b), PRODUCT)
        } else {
            format!("{}^{p}", paren(self.infix(b), ATOM))
        }
    }

    fn infix(&self, e: ExprId) -> (String, u8) {
        match self.node(e) {
            Node::Const(v) => {
                let prec = if v.get() < 0.0 { SUM } else { ATOM };
                (fmt_real(v.get()), prec)
            }
            Node::Symbol(s) => (self.symbol_name(*s).to_owned(), ATOM),
            Node::Func(f, a) => (format!("{}({})", f.name(), self.infix(*a).0), ATOM),
            Node::Add { constant, terms } => {
                let mut out = String::new();
                for (i, (b, k)) in terms.iter().enumerate() {
                    let k = k.get();
                    let body = paren(self.infix(*b), PRODUCT);
                    let body = if k.abs() == 1.0 {
                        body
                    } else {
                        format!("{}*{body}", fmt_real(k.abs()))
                    };
                    match (i, k < 0.0) {
                        (0, false) => {}
                        (0, true) => out.push('-'),
                        (_, false) => out.push_str(" + "),
                        (_, true) => out.push_str(" - "),
                    }
                    out.push_str(&body);
                }
                let c = constant.get();
                if c != 0.0 {
                    out.push_str(if c < 0.0 { " - " } else { " + " });
                    out.push_str(&fmt_real(c.abs()));
                }
                (out, SUM)
            }
            Node::Mul { coef, factors } => {
                let num: Vec<String> = factors
                    .iter()
                    .filter(|(_, p)| *p > 0)
                    .map(|&(b, p)| self.power(b, p))
                    .collect();
                let den: Vec<(ExprId, i32)> =
                    factors.iter().filter(|(_, p)| *p < 0).copied().collect();
                let c = coef.get();
                let mut out = String::new();
                if c < 0.0 {
                    out.push('-');
                }
                let mut parts = Vec::new();
                if c.abs() != 1.0 || num.is_empty() {
                    parts.push(fmt_real(c.abs()));
                }
                parts.extend(num);
                out.push_str(&parts.join("*"));
                match den.as_slice() {
                    [] => {}
                    [(b, -1)] => {
                        out.push('/');
                        out.push_str(&paren(self.infix(*b), POWER));
                    }
                    [(b, p)] => {
                        out.push('/');
                        out.push_str(&self.power(*b, p.saturating_neg()));
                    }
                    _ => {
                        let d: Vec<String> = den
                            .iter()
                            .map(|&(b, p)| self.power(b, p.saturating_neg()))
                            .collect();
                        out.push_str("/(");
                        out.push_str(&d.join("*"));
                        out.push(')');
                    }
                }
                (out, if c < 0.0 { SUM } else { PRODUCT })
            }
        }
    }
}
