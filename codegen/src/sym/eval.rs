//! Numeric evaluation in `f64`, and substitution of symbols (or of whole nodes) by
//! expressions.
//!
//! Both walk the sub-graph reachable from the roots in increasing id order (children
//! before parents), so each shared node is visited once and nothing recurses. A symbol
//! whose slot is missing from `env` evaluates to `NaN`.

use std::collections::BTreeMap;

use super::graph::{ExprId, Graph, Node, SymbolId};

impl Graph {
    /// The value of `e` with symbol `s` bound to `env[s.index()]`.
    pub fn eval(&self, e: ExprId, env: &[f64]) -> f64 {
        self.eval_many(&[e], env)
            .first()
            .copied()
            .unwrap_or(f64::NAN)
    }

    /// The values of several roots in one pass over their shared sub-graph.
    pub fn eval_many(&self, roots: &[ExprId], env: &[f64]) -> Vec<f64> {
        let order = self.reachable(roots, |_| true);
        let mut val = vec![f64::NAN; order.last().map_or(0, |e| e.index() + 1)];
        for e in order {
            let at = |val: &[f64], b: &ExprId| val.get(b.index()).copied().unwrap_or(f64::NAN);
            let v = match self.node(e) {
                Node::Const(c) => c.get(),
                Node::Symbol(s) => env.get(s.index()).copied().unwrap_or(f64::NAN),
                Node::Add { constant, terms } => {
                    let mut acc = constant.get();
                    for (b, k) in terms {
                        acc += k.get() * at(&val, b);
                    }
                    acc
                }
                Node::Mul { coef, factors } => {
                    let mut acc = coef.get();
                    for (b, p) in factors {
                        acc *= at(&val, b).powi(*p);
                    }
                    acc
                }
                Node::Func(f, a) => f.apply(at(&val, a)),
            };
            val[e.index()] = v;
        }
        roots
            .iter()
            .map(|r| val.get(r.index()).copied().unwrap_or(f64::NAN))
            .collect()
    }

    /// `e` with each symbol of `map` replaced by its expression (simultaneously), rebuilt
    /// through the smart constructors so the result is canonical.
    pub fn substitute(&mut self, e: ExprId, map: &[(SymbolId, ExprId)]) -> ExprId {
        self.substitute_many(&[e], map)
            .first()
            .copied()
            .unwrap_or(e)
    }

    /// [`Graph::substitute`] for several roots sharing one memo.
    pub fn substitute_many(&mut self, roots: &[ExprId], map: &[(SymbolId, ExprId)]) -> Vec<ExprId> {
        let touches = |g: &Graph, n: ExprId| map.iter().any(|&(s, _)| g.depends_on_symbol(n, s));
        let order = self.reachable(roots, |n| touches(self, n));
        self.rebuild(roots, order, |g, n| match g.node(n) {
            Node::Symbol(s) => map.iter().rev().find(|&&(k, _)| k == *s).map(|&(_, v)| v),
            _ => None,
        })
    }

    /// `roots` with every node of `map` replaced by its image (simultaneously; images are
    /// not rewritten again), rebuilt through the smart constructors.
    pub fn replace_nodes(
        &mut self,
        roots: &[ExprId],
        map: &BTreeMap<ExprId, ExprId>,
    ) -> Vec<ExprId> {
        let order = self.reachable(roots, |_| true);
        self.rebuild(roots, order, |_, n| map.get(&n).copied())
    }

    /// Rebuilds the nodes of `order` (ascending ids: children first), each one replaced by
    /// `replace` when that gives an image, otherwise rebuilt from its rebuilt children.
    fn rebuild(
        &mut self,
        roots: &[ExprId],
        order: Vec<ExprId>,
        replace: impl Fn(&Graph, ExprId) -> Option<ExprId>,
    ) -> Vec<ExprId> {
        let mut new: Vec<Option<ExprId>> = vec![None; order.last().map_or(0, |e| e.index() + 1)];
        let get =
            |new: &[Option<ExprId>], c: ExprId| new.get(c.index()).copied().flatten().unwrap_or(c);
        for n in order {
            let rebuilt = match (replace(self, n), self.node(n).clone()) {
                (Some(image), _) => image,
                (None, Node::Const(_) | Node::Symbol(_)) => n,
                (None, Node::Add { constant, terms }) => {
                    let t: Vec<_> = terms
                        .iter()
                        .map(|&(b, k)| (get(&new, b), k.get()))
                        .collect();
                    self.linear(constant.get(), &t)
                }
                (None, Node::Mul { coef, factors }) => {
                    let f: Vec<_> = factors.iter().map(|&(b, p)| (get(&new, b), p)).collect();
                    self.monomial(coef.get(), f)
                }
                (None, Node::Func(f, a)) => {
                    let a = get(&new, a);
                    self.func(f, a)
                }
            };
            if let Some(slot) = new.get_mut(n.index()) {
                *slot = Some(rebuilt);
            }
        }
        roots.iter().map(|&r| get(&new, r)).collect()
    }
}
