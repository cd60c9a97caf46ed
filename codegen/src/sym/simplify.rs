//! Smart constructors: every expression is simplified to canonical form as it is built.
//!
//! Rules (none changes a value for finite inputs whose result is finite):
//! - constant folding, including functions of constants (kept symbolic when the result
//!   would not be finite, e.g. `ln(-1)`);
//! - sums: flattening, `x + 0 → x`, like terms merged (`2x + 3x → 5x`, `x − x → 0`),
//!   terms ordered by id, a constant factor of a product moved into the term coefficient
//!   (so `a·b + b·a → 2·a·b`);
//! - products: flattening, `x·0 → 0`, `x·1 → x`, equal bases merged by adding integer
//!   powers (`x·x → x²`, `x²·x⁻¹ → x`, `(xᵃ)ᵇ → xᵃᵇ`), constants gathered into one
//!   coefficient, factors ordered by id;
//! - a constant times a sum is distributed into the sum (`−(a − b) → b − a`, double
//!   negation disappears), which keeps sums canonical; the CSE pass factors equal
//!   coefficients back out when it emits code.
//!
//! Powers are `i32`; merging powers saturates instead of overflowing.

use super::graph::{ExprId, Func, Graph, Node, Real};

fn norm(v: f64) -> f64 {
    if v == 0.0 {
        0.0
    } else {
        v
    }
}

impl Graph {
    /// The constant `v` (`-0.0` is stored as `0.0`).
    pub fn constant(&mut self, v: f64) -> ExprId {
        self.intern(Node::Const(Real(norm(v))))
    }

    /// The constant zero.
    pub fn zero(&mut self) -> ExprId {
        self.constant(0.0)
    }

    /// The constant one.
    pub fn one(&mut self) -> ExprId {
        self.constant(1.0)
    }

    /// `a + b`.
    pub fn add(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.linear(0.0, &[(a, 1.0), (b, 1.0)])
    }

    /// `a − b`.
    pub fn sub(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.linear(0.0, &[(a, 1.0), (b, -1.0)])
    }

    /// `−a`.
    pub fn neg(&mut self, a: ExprId) -> ExprId {
        self.linear(0.0, &[(a, -1.0)])
    }

    /// `c · a` for a constant `c`.
    pub fn scale(&mut self, a: ExprId, c: f64) -> ExprId {
        self.linear(0.0, &[(a, c)])
    }

    /// `Σ terms` (an empty sum is zero).
    pub fn sum(&mut self, terms: &[ExprId]) -> ExprId {
        let t: Vec<(ExprId, f64)> = terms.iter().map(|&e| (e, 1.0)).collect();
        self.linear(0.0, &t)
    }

    /// `constant + Σ coef · expr`, the general sum constructor.
    pub fn linear(&mut self, constant: f64, terms: &[(ExprId, f64)]) -> ExprId {
        let mut c = constant;
        let mut out: Vec<(ExprId, f64)> = Vec::with_capacity(terms.len());
        for &(e, k) in terms {
            if k == 0.0 {
                continue;
            }
            match self.node(e).clone() {
                Node::Const(v) => c += k * v.get(),
                Node::Add { constant, terms } => {
                    c += k * constant.get();
                    out.extend(terms.iter().map(|&(b, kb)| (b, k * kb.get())));
                }
                Node::Mul { coef, factors } if coef.get() != 1.0 => {
                    let base = self.monomial(1.0, factors);
                    out.push((base, k * coef.get()));
                }
                _ => out.push((e, k)),
            }
        }
        out.sort_by_key(|&(b, _)| b);
        let mut merged: Vec<(ExprId, Real)> = Vec::with_capacity(out.len());
        for (b, k) in out {
            match merged.last_mut() {
                Some((lb, lk)) if *lb == b => lk.0 += k,
                _ => merged.push((b, Real(k))),
            }
        }
        merged.retain(|(_, k)| k.get() != 0.0);
        let c = norm(c);
        match merged.as_slice() {
            [] => self.constant(c),
            [(b, k)] if c == 0.0 => {
                let (b, k) = (*b, k.get());
                self.monomial(k, vec![(b, 1)])
            }
            _ => self.intern(Node::Add {
                constant: Real(c),
                terms: merged,
            }),
        }
    }

    /// `a · b`.
    pub fn mul(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.monomial(1.0, vec![(a, 1), (b, 1)])
    }

    /// `a / b`.
    pub fn div(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.monomial(1.0, vec![(a, 1), (b, -1)])
    }

    /// `Π factors` (an empty product is one).
    pub fn product(&mut self, factors: &[ExprId]) -> ExprId {
        self.monomial(1.0, factors.iter().map(|&e| (e, 1)).collect())
    }

    /// `aⁿ` for an integer `n` (`a⁰ = 1`).
    pub fn powi(&mut self, a: ExprId, n: i32) -> ExprId {
        self.monomial(1.0, vec![(a, n)])
    }

    /// `coef · Π base^power`, the general product constructor.
    pub fn monomial(&mut self, coef: f64, factors: Vec<(ExprId, i32)>) -> ExprId {
        let mut c = coef;
        let mut out: Vec<(ExprId, i32)> = Vec::with_capacity(factors.len());
        for (e, p) in factors {
            if p == 0 {
                continue;
            }
            match self.node(e) {
                Node::Const(v) => c *= v.get().powi(p),
                Node::Mul { coef, factors } => {
                    c *= coef.get().powi(p);
                    out.extend(factors.iter().map(|&(b, pb)| (b, pb.saturating_mul(p))));
                }
                _ => out.push((e, p)),
            }
        }
        if c == 0.0 {
            return self.zero();
        }
        out.sort_by_key(|&(b, _)| b);
        let mut merged: Vec<(ExprId, i32)> = Vec::with_capacity(out.len());
        for (b, p) in out {
            match merged.last_mut() {
                Some((lb, lp)) if *lb == b => *lp = lp.saturating_add(p),
                _ => merged.push((b, p)),
            }
        }
        merged.retain(|&(_, p)| p != 0);
        match merged.as_slice() {
            [] => self.constant(c),
            [(b, 1)] if c == 1.0 => *b,
            [(b, 1)] if matches!(self.node(*b), Node::Add { .. }) => {
                let b = *b;
                self.linear(0.0, &[(b, c)])
            }
            _ => self.intern(Node::Mul {
                coef: Real(norm(c)),
                factors: merged,
            }),
        }
    }

    /// `f(a)`, folded when `a` is a constant and the result is finite.
    pub fn func(&mut self, f: Func, a: ExprId) -> ExprId {
        if let Some(v) = self.as_const(a) {
            let r = f.apply(v);
            if r.is_finite() {
                return self.constant(r);
            }
        }
        self.intern(Node::Func(f, a))
    }

    /// `√a`.
    pub fn sqrt(&mut self, a: ExprId) -> ExprId {
        self.func(Func::Sqrt, a)
    }

    /// `sin a`.
    pub fn sin(&mut self, a: ExprId) -> ExprId {
        self.func(Func::Sin, a)
    }

    /// `cos a`.
    pub fn cos(&mut self, a: ExprId) -> ExprId {
        self.func(Func::Cos, a)
    }

    /// `tan a`.
    pub fn tan(&mut self, a: ExprId) -> ExprId {
        self.func(Func::Tan, a)
    }

    /// `exp a`.
    pub fn exp(&mut self, a: ExprId) -> ExprId {
        self.func(Func::Exp, a)
    }

    /// `ln a`.
    pub fn ln(&mut self, a: ExprId) -> ExprId {
        self.func(Func::Ln, a)
    }
}
