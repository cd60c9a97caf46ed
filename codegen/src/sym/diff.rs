//! Symbolic differentiation: the chain rule for every node kind and function, memoised
//! per `(expression, symbol)`.
//!
//! An expression that does not depend on the symbol has the constant zero node as its
//! derivative, found from the node's free-symbol set without looking inside it; the
//! derivative is then built with the smart constructors, so structural zeros are exact
//! and callers can drop them by [`Graph::is_zero`]. The walk is iterative (children before
//! parents in id order), so deep expressions cannot overflow the stack.
//!
//! Rules: `(Σ kᵢ bᵢ)' = Σ kᵢ bᵢ'`; `(c Π bᵢ^pᵢ)' = Σᵢ c pᵢ bᵢ^(pᵢ−1) Πⱼ≠ᵢ bⱼ^pⱼ · bᵢ'`;
//! `√a' = a' / (2√a)`, `sin' = cos`, `cos' = −sin`, `tan' = 1 + tan²`, `exp' = exp`,
//! `ln a' = a' / a`.

use super::graph::{ExprId, Func, Graph, Node, SymbolId};

impl Graph {
    /// `∂e/∂wrt`.
    pub fn diff(&mut self, e: ExprId, wrt: SymbolId) -> ExprId {
        if !self.depends_on_symbol(e, wrt) {
            return self.zero();
        }
        if let Some(&d) = self.diff_memo.get(&(e, wrt)) {
            return d;
        }
        let order = self.reachable(&[e], |n| {
            self.depends_on_symbol(n, wrt) && !self.diff_memo.contains_key(&(n, wrt))
        });
        for n in order {
            let d = self.diff_node(n, wrt);
            self.diff_memo.insert((n, wrt), d);
        }
        self.diff_memo
            .get(&(e, wrt))
            .copied()
            .unwrap_or_else(|| self.constant(f64::NAN))
    }

    /// The derivative of `e` when every child's derivative is already memoised (or zero).
    fn child_diff(&mut self, c: ExprId, wrt: SymbolId) -> ExprId {
        if !self.depends_on_symbol(c, wrt) {
            return self.zero();
        }
        match self.diff_memo.get(&(c, wrt)) {
            Some(&d) => d,
            None => self.constant(f64::NAN),
        }
    }

    fn diff_node(&mut self, e: ExprId, wrt: SymbolId) -> ExprId {
        match self.node(e).clone() {
            Node::Const(_) => self.zero(),
            Node::Symbol(s) => {
                if s == wrt {
                    self.one()
                } else {
                    self.zero()
                }
            }
            Node::Add { terms, .. } => {
                let mut out = Vec::with_capacity(terms.len());
                for (b, k) in terms {
                    let db = self.child_diff(b, wrt);
                    out.push((db, k.get()));
                }
                self.linear(0.0, &out)
            }
            Node::Mul { coef, factors } => {
                let mut out = Vec::new();
                for (i, &(b, p)) in factors.iter().enumerate() {
                    if !self.depends_on_symbol(b, wrt) {
                        continue;
                    }
                    let db = self.child_diff(b, wrt);
                    let mut fs = factors.clone();
                    fs[i].1 = p.saturating_sub(1);
                    fs.push((db, 1));
                    let term = self.monomial(coef.get() * f64::from(p), fs);
                    out.push((term, 1.0));
                }
                self.linear(0.0, &out)
            }
            Node::Func(f, a) => {
                let da = self.child_diff(a, wrt);
                let outer = match f {
                    Func::Sqrt => {
                        let s = self.sqrt(a);
                        self.monomial(0.5, vec![(s, -1)])
                    }
                    Func::Sin => self.cos(a),
                    Func::Cos => {
                        let s = self.sin(a);
                        self.neg(s)
                    }
                    Func::Tan => {
                        let t = self.tan(a);
                        let t2 = self.powi(t, 2);
                        self.linear(1.0, &[(t2, 1.0)])
                    }
                    Func::Exp => self.exp(a),
                    Func::Ln => self.powi(a, -1),
                };
                self.mul(outer, da)
            }
        }
    }
}
