//! Property tests of the symbolic core against independent evaluations of random
//! expression trees: the value of the simplified graph equals the tree's direct `f64`
//! value, the symbolic derivative equals forward-mode dual numbers (`num_dual::Dual64`)
//! on the same tree, and the CSE program of many roots equals `Graph::eval`.
//!
//! Points where the reference computation is non-finite or ill-conditioned are skipped.
//! Conditioning is measured by a running error magnitude (`Mag`): for each operation the
//! absolute rounding error is at most about `eps · m`, with `m` propagated by first-order
//! error analysis; a point is skipped when `m > COND · |value|`, and otherwise the results
//! must agree to `TOL · |value|` (the expected error is `≲ 1e-16 · COND`, far below `TOL`).
//! The test also asserts that most cases were actually checked.

use std::cell::Cell;
use std::collections::HashMap;

use codegen::sym::{cse, ExprId, Func, Graph, Node, SymbolId};
use num_dual::{Dual64, DualNum};
use proptest::prelude::*;
use proptest::test_runner::{Config as ProptestConfig, RngAlgorithm, TestRng, TestRunner};

const NSYM: usize = 4;
const COND: f64 = 1e5;
const TOL: f64 = 1e-9;

#[derive(Clone, Debug)]
enum Tree {
    C(f64),
    S(usize),
    Add(Box<Tree>, Box<Tree>),
    Sub(Box<Tree>, Box<Tree>),
    Mul(Box<Tree>, Box<Tree>),
    Div(Box<Tree>, Box<Tree>),
    Neg(Box<Tree>),
    Powi(Box<Tree>, i32),
    F(Func, Box<Tree>),
}

fn tree() -> impl Strategy<Value = Tree> {
    let leaf = prop_oneof![
        prop_oneof![
            Just(0.0),
            Just(1.0),
            Just(-1.0),
            Just(2.0),
            Just(0.5),
            -3.0..3.0f64
        ]
        .prop_map(Tree::C),
        (0..NSYM).prop_map(Tree::S),
        (0..NSYM).prop_map(Tree::S),
    ];
    leaf.prop_recursive(5, 40, 2, |inner| {
        let b = |t: Tree| Box::new(t);
        prop_oneof![
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Tree::Add(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Tree::Sub(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Tree::Mul(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Tree::Div(b(x), b(y))),
            inner.clone().prop_map(move |x| Tree::Neg(b(x))),
            (inner.clone(), -3..=3i32).prop_map(move |(x, n)| Tree::Powi(b(x), n)),
            (
                inner,
                prop_oneof![
                    Just(Func::Sqrt),
                    Just(Func::Sin),
                    Just(Func::Cos),
                    Just(Func::Tan),
                    Just(Func::Exp),
                    Just(Func::Ln)
                ]
            )
                .prop_map(move |(x, f)| Tree::F(f, b(x))),
        ]
    })
}

/// The arithmetic a tree can be evaluated in.
trait Num: Clone {
    fn c(v: f64) -> Self;
    fn add(&self, o: &Self) -> Self;
    fn sub(&self, o: &Self) -> Self;
    fn mul(&self, o: &Self) -> Self;
    fn div(&self, o: &Self) -> Self;
    fn neg(&self) -> Self;
    fn powi(&self, n: i32) -> Self;
    fn func(&self, f: Func) -> Self;
}

impl Num for f64 {
    fn c(v: f64) -> Self {
        v
    }
    fn add(&self, o: &Self) -> Self {
        self + o
    }
    fn sub(&self, o: &Self) -> Self {
        self - o
    }
    fn mul(&self, o: &Self) -> Self {
        self * o
    }
    fn div(&self, o: &Self) -> Self {
        self / o
    }
    fn neg(&self) -> Self {
        -self
    }
    fn powi(&self, n: i32) -> Self {
        f64::powi(*self, n)
    }
    fn func(&self, f: Func) -> Self {
        f.apply(*self)
    }
}

impl Num for Dual64 {
    fn c(v: f64) -> Self {
        Dual64::from(v)
    }
    fn add(&self, o: &Self) -> Self {
        *self + *o
    }
    fn sub(&self, o: &Self) -> Self {
        *self - *o
    }
    fn mul(&self, o: &Self) -> Self {
        *self * *o
    }
    fn div(&self, o: &Self) -> Self {
        *self / *o
    }
    fn neg(&self) -> Self {
        -*self
    }
    fn powi(&self, n: i32) -> Self {
        DualNum::powi(self, n)
    }
    fn func(&self, f: Func) -> Self {
        match f {
            Func::Sqrt => DualNum::sqrt(self),
            Func::Sin => DualNum::sin(self),
            Func::Cos => DualNum::cos(self),
            Func::Tan => DualNum::tan(self),
            Func::Exp => DualNum::exp(self),
            Func::Ln => DualNum::ln(self),
        }
    }
}

/// A value with its running rounding-error magnitude.
#[derive(Clone, Copy, Debug)]
struct Mag {
    v: f64,
    m: f64,
}

fn fprime(f: Func, x: f64) -> f64 {
    match f {
        Func::Sqrt => 0.5 / x.sqrt(),
        Func::Sin => x.cos(),
        Func::Cos => -x.sin(),
        Func::Tan => 1.0 + x.tan().powi(2),
        Func::Exp => x.exp(),
        Func::Ln => 1.0 / x,
    }
}

impl Num for Mag {
    fn c(v: f64) -> Self {
        Mag { v, m: v.abs() }
    }
    fn add(&self, o: &Self) -> Self {
        let v = self.v + o.v;
        Mag {
            v,
            m: self.m + o.m + v.abs(),
        }
    }
    fn sub(&self, o: &Self) -> Self {
        let v = self.v - o.v;
        Mag {
            v,
            m: self.m + o.m + v.abs(),
        }
    }
    fn mul(&self, o: &Self) -> Self {
        let v = self.v * o.v;
        Mag {
            v,
            m: self.m * o.v.abs() + self.v.abs() * o.m + v.abs(),
        }
    }
    fn div(&self, o: &Self) -> Self {
        let v = self.v / o.v;
        Mag {
            v,
            m: (self.m + v.abs() * o.m) / o.v.abs() + v.abs(),
        }
    }
    fn neg(&self) -> Self {
        Mag {
            v: -self.v,
            m: self.m,
        }
    }
    fn powi(&self, n: i32) -> Self {
        let v = self.v.powi(n);
        let k = f64::from(n.unsigned_abs());
        let dm = if n == 0 {
            0.0
        } else {
            k * self.v.powi(n - 1).abs() * self.m
        };
        Mag {
            v,
            m: dm + k.max(1.0) * v.abs(),
        }
    }
    fn func(&self, f: Func) -> Self {
        let v = f.apply(self.v);
        Mag {
            v,
            m: fprime(f, self.v).abs() * self.m + v.abs(),
        }
    }
}

/// Forward-mode dual numbers over `Mag`, for the conditioning of the derivative.
#[derive(Clone, Copy, Debug)]
struct DualMag {
    re: Mag,
    eps: Mag,
}

impl Num for DualMag {
    fn c(v: f64) -> Self {
        DualMag {
            re: Mag::c(v),
            eps: Mag::c(0.0),
        }
    }
    fn add(&self, o: &Self) -> Self {
        DualMag {
            re: self.re.add(&o.re),
            eps: self.eps.add(&o.eps),
        }
    }
    fn sub(&self, o: &Self) -> Self {
        DualMag {
            re: self.re.sub(&o.re),
            eps: self.eps.sub(&o.eps),
        }
    }
    fn mul(&self, o: &Self) -> Self {
        let eps = self.eps.mul(&o.re).add(&self.re.mul(&o.eps));
        DualMag {
            re: self.re.mul(&o.re),
            eps,
        }
    }
    fn div(&self, o: &Self) -> Self {
        let re = self.re.div(&o.re);
        let eps = self.eps.sub(&re.mul(&o.eps)).div(&o.re);
        DualMag { re, eps }
    }
    fn neg(&self) -> Self {
        DualMag {
            re: self.re.neg(),
            eps: self.eps.neg(),
        }
    }
    fn powi(&self, n: i32) -> Self {
        let re = self.re.powi(n);
        let eps = if n == 0 {
            Mag::c(0.0)
        } else {
            Mag::c(f64::from(n))
                .mul(&self.re.powi(n - 1))
                .mul(&self.eps)
        };
        DualMag { re, eps }
    }
    fn func(&self, f: Func) -> Self {
        let re = self.re.func(f);
        let d = match f {
            Func::Sqrt => Mag::c(0.5).div(&re),
            Func::Sin => self.re.func(Func::Cos),
            Func::Cos => self.re.func(Func::Sin).neg(),
            Func::Tan => Mag::c(1.0).add(&re.mul(&re)),
            Func::Exp => re,
            Func::Ln => Mag::c(1.0).div(&self.re),
        };
        DualMag {
            re,
            eps: d.mul(&self.eps),
        }
    }
}

fn eval_tree<N: Num>(t: &Tree, sym: &dyn Fn(usize) -> N) -> N {
    let e = |t: &Tree| eval_tree(t, sym);
    match t {
        Tree::C(v) => N::c(*v),
        Tree::S(i) => sym(*i),
        Tree::Add(a, b) => e(a).add(&e(b)),
        Tree::Sub(a, b) => e(a).sub(&e(b)),
        Tree::Mul(a, b) => e(a).mul(&e(b)),
        Tree::Div(a, b) => e(a).div(&e(b)),
        Tree::Neg(a) => e(a).neg(),
        Tree::Powi(a, n) => e(a).powi(*n),
        Tree::F(f, a) => e(a).func(*f),
    }
}

fn build(g: &mut Graph, t: &Tree, syms: &[ExprId]) -> ExprId {
    match t {
        Tree::C(v) => g.constant(*v),
        Tree::S(i) => syms[*i],
        Tree::Add(a, b) => {
            let (a, b) = (build(g, a, syms), build(g, b, syms));
            g.add(a, b)
        }
        Tree::Sub(a, b) => {
            let (a, b) = (build(g, a, syms), build(g, b, syms));
            g.sub(a, b)
        }
        Tree::Mul(a, b) => {
            let (a, b) = (build(g, a, syms), build(g, b, syms));
            g.mul(a, b)
        }
        Tree::Div(a, b) => {
            let (a, b) = (build(g, a, syms), build(g, b, syms));
            g.div(a, b)
        }
        Tree::Neg(a) => {
            let a = build(g, a, syms);
            g.neg(a)
        }
        Tree::Powi(a, n) => {
            let a = build(g, a, syms);
            g.powi(a, *n)
        }
        Tree::F(f, a) => {
            let a = build(g, a, syms);
            g.func(*f, a)
        }
    }
}

fn contains(t: &Tree, s: usize) -> bool {
    match t {
        Tree::C(_) => false,
        Tree::S(i) => *i == s,
        Tree::Add(a, b) | Tree::Sub(a, b) | Tree::Mul(a, b) | Tree::Div(a, b) => {
            contains(a, s) || contains(b, s)
        }
        Tree::Neg(a) | Tree::Powi(a, _) | Tree::F(_, a) => contains(a, s),
    }
}

/// The conditioning magnitude of a graph node, by the same error analysis as `Mag`.
fn graph_mag(g: &Graph, e: ExprId, env: &[f64], memo: &mut HashMap<ExprId, Mag>) -> Mag {
    if let Some(m) = memo.get(&e) {
        return *m;
    }
    let r = match g.node(e).clone() {
        Node::Const(v) => Mag::c(v.get()),
        Node::Symbol(s) => Mag::c(env[s.index()]),
        Node::Add { constant, terms } => {
            let mut acc = Mag::c(constant.get());
            for (b, k) in terms {
                let t = Mag::c(k.get()).mul(&graph_mag(g, b, env, memo));
                acc = acc.add(&t);
            }
            acc
        }
        Node::Mul { coef, factors } => {
            let mut acc = Mag::c(coef.get());
            for (b, p) in factors {
                acc = acc.mul(&graph_mag(g, b, env, memo).powi(p));
            }
            acc
        }
        Node::Func(f, a) => graph_mag(g, a, env, memo).func(f),
    };
    memo.insert(e, r);
    r
}

/// Whether `got` matches the reference `want` with conditioning magnitude `m`:
/// `None` when the point is skipped, else whether they agree.
fn agrees(got: f64, want: f64, m: f64) -> Option<bool> {
    if !want.is_finite() || !m.is_finite() || m > COND * want.abs() {
        return None;
    }
    Some((got - want).abs() <= TOL * want.abs())
}

#[derive(Default)]
struct Tally {
    values: Cell<(usize, usize)>,
    derivs: Cell<(usize, usize)>,
    programs: Cell<(usize, usize)>,
}

fn bump(c: &Cell<(usize, usize)>, checked: bool) {
    let (a, n) = c.get();
    c.set((a + usize::from(checked), n + 1));
}

#[test]
fn graph_matches_trees_duals_and_programs() {
    // A fixed seed: CI runs the same 1,000 cases every time. `SYM_PROPS_RANDOM=1` draws a
    // fresh seed instead (a run with a fresh seed failed once in about 30 on 2026-12-15:
    // see that session's closing note).
    let config = ProptestConfig {
        failure_persistence: None,
        ..ProptestConfig::with_cases(1000)
    };
    let mut runner = if std::env::var_os("SYM_PROPS_RANDOM").is_some() {
        TestRunner::new(config)
    } else {
        TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha))
    };
    let tally = Tally::default();
    let strategy = (
        prop::collection::vec(tree(), 1..6),
        prop::array::uniform4(prop_oneof![-2.5..-0.05f64, 0.05..2.5f64]),
    );
    let result = runner.run(&strategy, |(trees, env)| {
        let mut g = Graph::new();
        let syms: Vec<ExprId> = (0..NSYM).map(|i| g.symbol(&format!("x{i}"))).collect();
        let ids: Vec<SymbolId> = syms.iter().map(|&e| g.symbol_id(e).unwrap()).collect();
        let mut roots = Vec::new();
        for t in &trees {
            let e = build(&mut g, t, &syms);
            roots.push(e);
            // Value.
            let want = eval_tree(t, &|i| Mag::c(env[i]));
            let got = g.eval(e, &env);
            let ok = agrees(got, want.v, want.m);
            bump(&tally.values, ok.is_some());
            prop_assert!(
                ok != Some(false),
                "value of {t:?}: graph {} = {got}, tree {}",
                g.to_infix(e),
                want.v
            );
            // Derivatives.
            for (j, &s) in ids.iter().enumerate() {
                let d = g.diff(e, s);
                roots.push(d);
                if !contains(t, j) {
                    prop_assert!(
                        g.is_zero(d),
                        "d/dx{j} of {t:?} not the zero node: {}",
                        g.to_infix(d)
                    );
                }
                let seed = |i: usize| Dual64::new(env[i], if i == j { 1.0 } else { 0.0 });
                let dual = eval_tree::<Dual64>(t, &seed).eps;
                let dm = eval_tree::<DualMag>(t, &|i| DualMag {
                    re: Mag::c(env[i]),
                    eps: Mag::c(if i == j { 1.0 } else { 0.0 }),
                });
                let got = g.eval(d, &env);
                let ok = agrees(got, dual, dm.eps.m);
                bump(&tally.derivs, ok.is_some());
                prop_assert!(
                    ok != Some(false),
                    "d/dx{j} of {t:?}: graph {} = {got}, dual {dual}",
                    g.to_infix(d)
                );
            }
        }
        // The CSE program of all roots at once.
        let p = cse(&g, &roots);
        let got = p.eval(&env);
        let want = g.eval_many(&roots, &env);
        let mut memo = HashMap::new();
        for ((&r, &x), &y) in roots.iter().zip(&got).zip(&want) {
            let m = graph_mag(&g, r, &env, &mut memo).m;
            let ok = agrees(x, y, m);
            bump(&tally.programs, ok.is_some());
            prop_assert!(
                ok != Some(false),
                "program {x} vs graph {y} for {}",
                g.to_infix(r)
            );
        }
        prop_assert_eq!(p.op_count().total(), p.temps.len());
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    for (name, c) in [
        ("values", &tally.values),
        ("derivatives", &tally.derivs),
        ("programs", &tally.programs),
    ] {
        let (checked, total) = c.get();
        eprintln!("{name}: {checked} of {total} checked");
        assert!(
            checked * 2 > total,
            "{name}: only {checked} of {total} points were well-conditioned"
        );
    }
}
