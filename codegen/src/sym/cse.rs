//! Common-subexpression elimination: lowering many roots of a [`Graph`] at once to a
//! straight-line [`Program`] of single-operation instructions.
//!
//! Every graph node reachable from the roots is computed once (hash-consing already made
//! equal sub-expressions one node), and every instruction is additionally value-numbered
//! (commutative operands ordered), so pieces shared below node level (`x*x` inside `x^2`
//! and `x^-2`, a common prefix `a*b` of the products `a*b*c` and `a*b*d`) are also
//! computed once. Each [`Instr`] is one binary or unary operation, so
//! [`Program::op_count`] is exactly what an emitter writing one statement per instruction
//! writes. Lowering rules:
//! - `c·Π bᵢ^pᵢ`: powers by repeated squaring (`x^3 = x*(x*x)`); the positive powers
//!   multiplied left to right, factors used by more products of the program first (ties
//!   in canonical order), so common prefixes are shared; then the coefficient `c` if it
//!   is not `±1`; then one division by the product of the negative powers
//!   (`x^-2 → 1/(x*x)`, 1 mul + 1 div). A negative power used by two or more products
//!   (the `1/s` of a Kalman gain) is instead computed once as a reciprocal temp `1/s`
//!   and multiplied in like a positive factor: one division in all instead of one per
//!   use. A coefficient `−1` is a negation (or the numerator `-1` when there is no other
//!   numerator).
//! - `c + Σ kᵢ bᵢ`: a coefficient `±1` costs nothing, other coefficients multiply; terms
//!   sharing the same `|k|` are summed first and multiplied once (`2a − 2b → 2*(a − b)`,
//!   a cheap factoring); negative terms are subtracted, the chain starting at the first
//!   positive term; a sum with no positive term is computed as the negation of the sum
//!   of magnitudes.
//!
//! Not done: factoring of common symbolic factors (`a·x + a·y` stays 2 mul + 1 add).

use std::fmt;
use std::hash::{Hash, Hasher};

use super::graph::{ExprId, Func, FxMap, Graph, Node, SymbolId};
use super::ops::OpCount;
use super::print::fmt_real;

/// An instruction operand. Constants compare and hash by their bits.
#[derive(Clone, Copy, Debug)]
pub enum Operand {
    /// The result of `temps[i]`.
    Temp(u32),
    Symbol(SymbolId),
    Const(f64),
}

impl Operand {
    fn key(&self) -> (u8, u64) {
        match *self {
            Operand::Const(v) => (0, v.to_bits()),
            Operand::Symbol(s) => (1, u64::from(s.0)),
            Operand::Temp(t) => (2, u64::from(t)),
        }
    }

    fn value(&self, env: &[f64], temps: &[f64]) -> f64 {
        match *self {
            Operand::Temp(t) => temps.get(t as usize).copied().unwrap_or(f64::NAN),
            Operand::Symbol(s) => env.get(s.index()).copied().unwrap_or(f64::NAN),
            Operand::Const(v) => v,
        }
    }

    /// The operand as text: `tN`, the symbol's name, or the constant.
    pub fn to_text(&self, graph: &Graph) -> String {
        match *self {
            Operand::Temp(t) => format!("t{t}"),
            Operand::Symbol(s) => graph.symbol_name(s).to_owned(),
            Operand::Const(v) => fmt_real(v),
        }
    }
}

impl PartialEq for Operand {
    fn eq(&self, other: &Self) -> bool {
        self.key() == other.key()
    }
}

impl Eq for Operand {}

impl Hash for Operand {
    fn hash<H: Hasher>(&self, state: &mut H) {
        self.key().hash(state);
    }
}

/// One emitted statement `let tN = ...;`: exactly one operation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Instr {
    Add(Operand, Operand),
    Sub(Operand, Operand),
    Mul(Operand, Operand),
    Div(Operand, Operand),
    Neg(Operand),
    Call(Func, Operand),
}

impl Instr {
    /// The single operation this instruction performs.
    pub fn op_count(&self) -> OpCount {
        let mut c = OpCount::default();
        match self {
            Instr::Add(..) | Instr::Sub(..) => c.add = 1,
            Instr::Mul(..) => c.mul = 1,
            Instr::Div(..) => c.div = 1,
            Instr::Neg(_) => c.neg = 1,
            Instr::Call(Func::Sqrt, _) => c.sqrt = 1,
            Instr::Call(Func::Sin | Func::Cos | Func::Tan, _) => c.trig = 1,
            Instr::Call(Func::Exp | Func::Ln, _) => c.explog = 1,
        }
        c
    }

    /// The operands read by this instruction.
    pub fn operands(&self) -> Vec<Operand> {
        match *self {
            Instr::Add(a, b) | Instr::Sub(a, b) | Instr::Mul(a, b) | Instr::Div(a, b) => vec![a, b],
            Instr::Neg(a) | Instr::Call(_, a) => vec![a],
        }
    }

    fn eval(&self, env: &[f64], temps: &[f64]) -> f64 {
        let v = |o: &Operand| o.value(env, temps);
        match self {
            Instr::Add(a, b) => v(a) + v(b),
            Instr::Sub(a, b) => v(a) - v(b),
            Instr::Mul(a, b) => v(a) * v(b),
            Instr::Div(a, b) => v(a) / v(b),
            Instr::Neg(a) => -v(a),
            Instr::Call(f, a) => f.apply(v(a)),
        }
    }

    /// The right-hand side as infix text (`a + b`, `-a`, `sin(a)`).
    pub fn to_text(&self, graph: &Graph) -> String {
        let t = |o: &Operand| o.to_text(graph);
        match self {
            Instr::Add(a, b) => format!("{} + {}", t(a), t(b)),
            Instr::Sub(a, b) => format!("{} - {}", t(a), t(b)),
            Instr::Mul(a, b) => format!("{} * {}", t(a), t(b)),
            Instr::Div(a, b) => format!("{} / {}", t(a), t(b)),
            Instr::Neg(a) => format!("-{}", t(a)),
            Instr::Call(f, a) => format!("{}({})", f.name(), t(a)),
        }
    }
}

/// A straight-line program: `temps[i]` may read symbols, constants and earlier temps;
/// `outputs[k]` is the value of the `k`-th root.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Program {
    pub temps: Vec<Instr>,
    pub outputs: Vec<Operand>,
}

impl Program {
    /// Runs the program in `f64`.
    pub fn eval(&self, env: &[f64]) -> Vec<f64> {
        let mut vals = Vec::with_capacity(self.temps.len());
        for i in &self.temps {
            let v = i.eval(env, &vals);
            vals.push(v);
        }
        self.outputs.iter().map(|o| o.value(env, &vals)).collect()
    }

    /// The operations of all instructions.
    pub fn op_count(&self) -> OpCount {
        let mut c = OpCount::default();
        for i in &self.temps {
            c += i.op_count();
        }
        c
    }

    /// How many times each temp is read (by later temps and by outputs), so an emitter can
    /// inline single-use temps without changing the operation count.
    pub fn use_counts(&self) -> Vec<usize> {
        let mut uses = vec![0; self.temps.len()];
        let ops = self
            .temps
            .iter()
            .flat_map(|i| i.operands())
            .chain(self.outputs.iter().copied());
        for o in ops {
            if let Operand::Temp(t) = o {
                if let Some(u) = uses.get_mut(t as usize) {
                    *u += 1;
                }
            }
        }
        uses
    }

    /// One line per temp (`t3 = t1 * x`) then one per output (`out0 = t3`).
    pub fn to_infix_lines(&self, graph: &Graph) -> Vec<String> {
        let temps = self
            .temps
            .iter()
            .enumerate()
            .map(|(i, t)| format!("t{i} = {}", t.to_text(graph)));
        let outs = self
            .outputs
            .iter()
            .enumerate()
            .map(|(i, o)| format!("out{i} = {}", o.to_text(graph)));
        temps.chain(outs).collect()
    }
}

impl fmt::Display for Program {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, t) in self.temps.iter().enumerate() {
            writeln!(f, "t{i} = {t:?}")?;
        }
        for (i, o) in self.outputs.iter().enumerate() {
            writeln!(f, "out{i} = {o:?}")?;
        }
        Ok(())
    }
}

/// Lowers `roots` to one program (see the module docs for the rules).
pub fn cse(graph: &Graph, roots: &[ExprId]) -> Program {
    let mut b = Builder {
        temps: Vec::new(),
        numbering: FxMap::default(),
    };
    let order = graph.reachable(roots, |_| true);
    let mut uses: FxMap<(ExprId, i32), usize> = FxMap::default();
    let mut coef_uses: FxMap<u64, usize> = FxMap::default();
    for &e in &order {
        if let Node::Mul { coef, factors } = graph.node(e) {
            for &f in factors {
                *uses.entry(f).or_default() += 1;
            }
            *coef_uses.entry(coef.get().abs().to_bits()).or_default() += 1;
        }
    }
    let mut ops: Vec<Option<Operand>> = vec![None; order.last().map_or(0, |e| e.index() + 1)];
    let get = |ops: &[Option<Operand>], e: ExprId| {
        ops.get(e.index())
            .copied()
            .flatten()
            .unwrap_or(Operand::Const(f64::NAN))
    };
    for e in order {
        let op = match graph.node(e) {
            Node::Const(v) => Operand::Const(v.get()),
            Node::Symbol(s) => Operand::Symbol(*s),
            Node::Func(f, a) => b.emit(Instr::Call(*f, get(&ops, *a))),
            Node::Mul { coef, factors } => {
                let fs: Vec<(Operand, i32, usize)> = factors
                    .iter()
                    .map(|&(x, p)| (get(&ops, x), p, uses.get(&(x, p)).copied().unwrap_or(0)))
                    .collect();
                let c = coef.get();
                b.product(
                    c,
                    &fs,
                    coef_uses.get(&c.abs().to_bits()).copied().unwrap_or(0),
                )
            }
            Node::Add { constant, terms } => {
                let ts: Vec<(Operand, f64)> = terms
                    .iter()
                    .map(|&(x, k)| (get(&ops, x), k.get()))
                    .collect();
                b.sum(constant.get(), &ts)
            }
        };
        if let Some(slot) = ops.get_mut(e.index()) {
            *slot = Some(op);
        }
    }
    Program {
        outputs: roots.iter().map(|&r| get(&ops, r)).collect(),
        temps: b.temps,
    }
}

struct Builder {
    temps: Vec<Instr>,
    numbering: FxMap<Instr, u32>,
}

impl Builder {
    fn emit(&mut self, i: Instr) -> Operand {
        let i = match i {
            Instr::Add(a, b) if b.key() < a.key() => Instr::Add(b, a),
            Instr::Mul(a, b) if b.key() < a.key() => Instr::Mul(b, a),
            other => other,
        };
        if let Some(&t) = self.numbering.get(&i) {
            return Operand::Temp(t);
        }
        let t = self.temps.len() as u32;
        self.temps.push(i);
        self.numbering.insert(i, t);
        Operand::Temp(t)
    }

    fn chain(&mut self, xs: &[Operand]) -> Option<Operand> {
        let (first, rest) = xs.split_first()?;
        let mut acc = *first;
        for &x in rest {
            acc = self.emit(Instr::Mul(acc, x));
        }
        Some(acc)
    }

    fn pow(&mut self, x: Operand, n: u32) -> Operand {
        let (mut base, mut n, mut acc) = (x, n, None);
        while n > 0 {
            if n & 1 == 1 {
                acc = Some(match acc {
                    None => base,
                    Some(a) => self.emit(Instr::Mul(a, base)),
                });
            }
            n >>= 1;
            if n > 0 {
                base = self.emit(Instr::Mul(base, base));
            }
        }
        acc.unwrap_or(Operand::Const(1.0))
    }

    /// `coef · Π xᵢ^pᵢ`. Factors come with the number of products in the program that
    /// use the same `(base, power)`: shared factors go first in the multiplication chain
    /// (so common prefixes are shared), and a negative power used more than once becomes
    /// one reciprocal temp that is multiplied in, instead of one division per use.
    ///
    /// A coefficient other than `±1` is one more factor, ordered by the number of
    /// products with the same coefficient magnitude (after the symbolic factors on ties),
    /// so `0.5·Te·w₁`, `0.5·Te·w₂` share `0.5·Te`.
    fn product(
        &mut self,
        coef: f64,
        factors: &[(Operand, i32, usize)],
        coef_uses: usize,
    ) -> Operand {
        let mut num: Vec<(usize, usize, Operand)> = Vec::new();
        let mut den = Vec::new();
        for (i, &(x, p, uses)) in factors.iter().enumerate() {
            let pw = self.pow(x, p.unsigned_abs());
            if p > 0 {
                num.push((uses, i, pw));
            } else if uses > 1 {
                let r = self.emit(Instr::Div(Operand::Const(1.0), pw));
                num.push((uses, i, r));
            } else {
                den.push(pw);
            }
        }
        let negate = coef == -1.0 && !num.is_empty();
        if coef.abs() != 1.0 || num.is_empty() {
            num.push((coef_uses, factors.len(), Operand::Const(coef)));
        }
        num.sort_by_key(|&(uses, i, _)| (std::cmp::Reverse(uses), i));
        let num: Vec<Operand> = num.into_iter().map(|(_, _, x)| x).collect();
        let num = self.chain(&num).unwrap_or(Operand::Const(coef));
        let out = match self.chain(&den) {
            Some(d) => self.emit(Instr::Div(num, d)),
            None => num,
        };
        if negate {
            self.emit(Instr::Neg(out))
        } else {
            out
        }
    }

    /// `Σ ±xᵢ` as `(magnitude operand, negative)`.
    fn signed_sum(&mut self, terms: &[(bool, Operand)]) -> (Operand, bool) {
        let start = terms.iter().position(|&(neg, _)| !neg);
        let all_neg = start.is_none();
        let start = start.unwrap_or(0);
        let mut acc = terms.get(start).map_or(Operand::Const(0.0), |&(_, x)| x);
        for (i, &(neg, x)) in terms.iter().enumerate() {
            if i == start {
                continue;
            }
            acc = if neg && !all_neg {
                self.emit(Instr::Sub(acc, x))
            } else {
                self.emit(Instr::Add(acc, x))
            };
        }
        (acc, all_neg)
    }

    fn sum(&mut self, constant: f64, terms: &[(Operand, f64)]) -> Operand {
        // Group non-unit coefficients by magnitude, in order of first appearance.
        let mut groups: Vec<(f64, Vec<(bool, Operand)>)> = Vec::new();
        let mut slots: Vec<Option<usize>> = Vec::new();
        for &(x, k) in terms {
            if k.abs() == 1.0 {
                slots.push(None);
                continue;
            }
            match groups
                .iter()
                .position(|(m, _)| m.to_bits() == k.abs().to_bits())
            {
                Some(g) => {
                    groups[g].1.push((k < 0.0, x));
                    slots.push(None);
                }
                None => {
                    slots.push(Some(groups.len()));
                    groups.push((k.abs(), vec![(k < 0.0, x)]));
                }
            }
        }
        let mut list: Vec<(bool, Operand)> = Vec::new();
        for (&(x, k), slot) in terms.iter().zip(&slots) {
            if k.abs() == 1.0 {
                list.push((k < 0.0, x));
            } else if let Some(g) = *slot {
                let (m, members) = groups[g].clone();
                let (inner, neg) = self.signed_sum(&members);
                let scaled = self.emit(Instr::Mul(Operand::Const(m), inner));
                list.push((neg, scaled));
            }
        }
        if constant != 0.0 {
            list.push((constant < 0.0, Operand::Const(constant.abs())));
        }
        let (acc, neg) = self.signed_sum(&list);
        if neg {
            self.emit(Instr::Neg(acc))
        } else {
            acc
        }
    }
}
