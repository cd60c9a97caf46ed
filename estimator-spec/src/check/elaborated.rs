//! What the expressions of a checked spec stand for once the code generator has
//! elaborated them (`let`s substituted, vector and matrix operations written out
//! element by element, constants folded, products of powers merged), and the limits on
//! it (see [`crate::limits`]):
//!
//! - every constant sub-expression is finite, and no divisor is a constant zero;
//! - no power overflows: `|n|` of `x ^ n`, and of powers of powers multiplied together,
//!   is at most [`MAX_EXPONENT`];
//! - no constant the simplifier may fold together (products of constants, powers of
//!   constants, merged like terms) can leave the scalar type's range: the bound on the
//!   decimal exponent of every coefficient stays within [`max_magnitude`];
//! - each expression's height and size with its `let`s substituted stay within
//!   [`MAX_ELABORATED_DEPTH`] and [`MAX_ELABORATED_SIZE`];
//! - the estimated generation cost of the whole filter stays within
//!   [`crate::limits::MAX_GENERATION_COST`].
//!
//! Each bound is computed once per node and once per `let` (a `let` used a thousand times
//! is measured once), so the pass is linear in the size of the spec as written.

use std::collections::BTreeSet;

use crate::diag::Diagnostic;
use crate::limits::{MAX_ELABORATED_DEPTH, MAX_ELABORATED_SIZE, MAX_EXPONENT};
use crate::model::{BinOp, Builtin, Estimator, Expr, ExprKind, Let, Precision, Shape, Span};

use super::consts::{eval_in, Value};

mod cost;

/// The largest decimal exponent `log10 |c|` of a constant coefficient that code of
/// `precision` may hold, with a margin for the factors differentiation brings out.
pub fn max_magnitude(precision: Precision) -> f64 {
    match precision {
        Precision::F64 => 300.0,
        Precision::F32 => 29.0,
    }
}

/// Bounds on what one expression elaborates to.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Measure {
    /// Tree height with `let`s substituted.
    pub depth: usize,
    /// Scalar operations (saturating).
    pub size: u64,
    /// Largest `|n|` of a symbol's power `sⁿ` once powers are merged (saturating).
    pub exponent: i64,
    /// Bounds on `log10 |c|` of the constant coefficients once constants are folded:
    /// at most `big`, at least `-small` (both ≥ 0). Dividing by a tiny coefficient makes
    /// a big one, so both are tracked; only `big` is limited.
    pub big: f64,
    pub small: f64,
    /// Per element of the value (row-major), the state elements it reads, directly or
    /// through `let`s: bit `i` for state element `i` (elements past 63 share bit 63;
    /// the cost is only estimated for at most [`crate::limits::MAX_STATES`] = 64 states).
    pub reads: Vec<u64>,
    /// Whether the expression reads a state, parameter, input or the period, directly or
    /// through `let`s (otherwise it is a constant, folded by the code generator).
    pub symbolic: bool,
}

impl Measure {
    /// A symbol (or a block of them) whose elements read `reads`.
    fn leaf(reads: Vec<u64>) -> Measure {
        Measure {
            depth: 1,
            exponent: 1,
            symbolic: true,
            reads,
            ..Measure::default()
        }
    }

    /// `self` and `other` combined under a node of `size` operations (the reads are
    /// set by the caller).
    fn join(mut self, other: &Measure, size: u64) -> Measure {
        self.depth = self.depth.max(other.depth);
        self.size = self.size.saturating_add(other.size);
        self.grow(size);
        self.exponent = self.exponent.max(other.exponent);
        self.big = self.big.max(other.big);
        self.small = self.small.max(other.small);
        self.symbolic |= other.symbolic;
        self
    }

    /// Every state element any element reads.
    pub fn all_reads(&self) -> u64 {
        self.reads.iter().fold(0, |a, r| a | r)
    }

    fn grow(&mut self, size: u64) {
        self.size = self.size.saturating_add(size);
    }
}

/// Walks expressions, reporting constant problems; lets are measured once.
struct Walker<'d> {
    diags: &'d mut Vec<Diagnostic>,
    /// Measures of the `let`s of the block being walked.
    lets: Vec<Measure>,
    /// Values of its constant `let`s (the code generator substitutes and folds them).
    values: Vec<Option<Value>>,
    /// Offset of each state block's first element.
    offsets: Vec<usize>,
    /// `(big, small)` of each parameter's default.
    param_magnitudes: Vec<(f64, f64)>,
    precision: Precision,
    /// Limits already reported in the current block (one report per limit and block:
    /// an expression over a limit usually makes those that use it be over it too).
    reported: BTreeSet<Limit>,
}

/// The limits on one expression.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Limit {
    Depth,
    Size,
    Exponent,
    Magnitude,
}

/// Checks every expression of `spec` (see the module doc) and its generation cost.
pub fn check(spec: &Estimator, diags: &mut Vec<Diagnostic>) {
    let mut w = Walker {
        diags,
        lets: Vec::new(),
        values: Vec::new(),
        offsets: spec.states.iter().map(|s| s.offset).collect(),
        param_magnitudes: spec
            .params
            .iter()
            .map(|p| {
                p.default.iter().fold((0.0, 0.0), |(b, s): (f64, f64), &v| {
                    let (vb, vs) = magnitude(v);
                    (b.max(vb), s.max(vs))
                })
            })
            .collect(),
        precision: spec.precision,
        reported: BTreeSet::new(),
    };
    w.block(&spec.process.lets);
    let transitions: Vec<(usize, Measure)> = spec
        .process
        .transitions
        .iter()
        .map(|t| (t.state, w.top(&t.value)))
        .collect();
    let mut models = Vec::new();
    for m in &spec.measurements {
        w.block(&m.lets);
        models.push(w.top(&m.model));
    }
    // The cost is only estimated for an otherwise valid spec.
    if w.diags.is_empty() {
        cost::check(spec, &transitions, &models, w.diags);
    }
}

/// `log10(10^a + 10^b)`: the coefficients of like terms merged in a sum add up.
fn log_add(a: f64, b: f64) -> f64 {
    let (hi, lo) = if a >= b { (a, b) } else { (b, a) };
    hi + (1.0 + 10f64.powf(lo - hi)).log10()
}

impl Walker<'_> {
    /// Measures the `let`s of a block, in order.
    fn block(&mut self, lets: &[Let]) {
        self.lets.clear();
        self.values.clear();
        self.reported.clear();
        for l in lets {
            let m = self.top(&l.value);
            let value = if m.symbolic {
                None
            } else {
                eval_in(&l.value, &self.values)
            };
            self.lets.push(m);
            self.values.push(value);
        }
    }

    /// Measures a top-level expression (a `let`'s value, an equation, a model) and
    /// checks it against the limits.
    fn top(&mut self, e: &Expr) -> Measure {
        let m = self.measure(e);
        if !m.symbolic {
            self.finite_constant(e);
        }
        self.limits(e.span, &m);
        m
    }

    fn limits(&mut self, span: Span, m: &Measure) {
        let magnitude = max_magnitude(self.precision);
        let checks = [
            (
                Limit::Depth,
                m.depth > MAX_ELABORATED_DEPTH,
                format!(
                    "{} levels, expected at most {MAX_ELABORATED_DEPTH}",
                    m.depth
                ),
                "expression too deep once its `let`s are substituted",
            ),
            (
                Limit::Size,
                m.size > MAX_ELABORATED_SIZE,
                format!(
                    "{} scalar operations, expected at most {MAX_ELABORATED_SIZE}",
                    m.size
                ),
                "expression too large once its `let`s are substituted",
            ),
            (
                Limit::Exponent,
                m.exponent > MAX_EXPONENT,
                format!(
                    "powers up to {}, expected at most {MAX_EXPONENT}",
                    m.exponent
                ),
                "power too high once powers of powers are multiplied out",
            ),
            (
                Limit::Magnitude,
                m.big > magnitude,
                format!(
                    "coefficients up to 1e{:.0}, expected at most 1e{magnitude:.0} in {}",
                    m.big,
                    self.precision.as_str()
                ),
                "constants may overflow once folded together",
            ),
        ];
        for (limit, over, label, message) in checks {
            if over && self.reported.insert(limit) {
                self.diags.push(
                    Diagnostic::new(span, message)
                        .label(label)
                        .note("see the limits in docs/spec-language.md"),
                );
            }
        }
    }

    fn measure(&mut self, e: &Expr) -> Measure {
        let mut m = self.node(e);
        m.depth += 1;
        m
    }

    fn node(&mut self, e: &Expr) -> Measure {
        let len = e.shape.len() as u64;
        match &e.kind {
            ExprKind::Num(v) => Measure {
                big: magnitude(*v).0,
                small: magnitude(*v).1,
                reads: vec![0],
                ..Measure::default()
            },
            ExprKind::State(i) => {
                let offset = self.offsets.get(*i).copied().unwrap_or(0);
                Measure::leaf((0..e.shape.len()).map(|k| bit(offset + k)).collect())
            }
            ExprKind::Param(i) => {
                // `estc gen --fix` folds the default into the code as a constant.
                let mut m = Measure::leaf(vec![0; e.shape.len()]);
                (m.big, m.small) = self.param_magnitudes.get(*i).copied().unwrap_or_default();
                m
            }
            ExprKind::Input(_) | ExprKind::Period => Measure::leaf(vec![0; e.shape.len()]),
            ExprKind::Local(i) => {
                let mut m = self.lets.get(*i).cloned().unwrap_or_default();
                m.depth = m.depth.saturating_sub(1);
                m
            }
            ExprKind::Neg(a) => {
                let mut m = self.measure(a);
                m.grow(len);
                m
            }
            ExprKind::Index(a, i) => {
                let mut m = self.measure(a);
                let width = match a.shape {
                    Shape::Matrix(_, c) => c,
                    _ => 1,
                };
                m.reads = select(&m.reads, i * width, width);
                m
            }
            ExprKind::Index2(a, i, j) => {
                let mut m = self.measure(a);
                let c = match a.shape {
                    Shape::Matrix(_, c) => c,
                    _ => 1,
                };
                m.reads = select(&m.reads, i * c + j, 1);
                m
            }
            ExprKind::Binary(op, a, b) => self.binary(*op, a, b, len),
            ExprKind::Pow(a, n) => {
                let mut m = self.measure(a);
                let abs = i64::from(*n).abs();
                m.exponent = m.exponent.saturating_mul(abs);
                let k = abs as f64;
                // A negative power turns tiny coefficients into big ones.
                (m.big, m.small) = if *n >= 0 {
                    (m.big * k, m.small * k)
                } else {
                    (m.small * k, m.big * k)
                };
                m.grow(1);
                m
            }
            ExprKind::Literal(items) => {
                let ms = self.operands(&items.iter().collect::<Vec<_>>());
                let reads = ms.iter().flat_map(|m| m.reads.iter().copied()).collect();
                let mut m = ms.iter().fold(Measure::default(), |acc, m| acc.join(m, 0));
                m.reads = reads;
                m
            }
            ExprKind::Call(f, args) => self.call(*f, args, e),
        }
    }

    /// The measures of the operands of one node. When some operand is symbolic, the
    /// constant ones are what the code generator folds: their values are checked.
    fn operands(&mut self, items: &[&Expr]) -> Vec<Measure> {
        let ms: Vec<Measure> = items.iter().map(|i| self.measure(i)).collect();
        if ms.iter().any(|m| m.symbolic) {
            for (item, m) in items.iter().zip(&ms) {
                // A constant `let` was checked where it is defined.
                if !m.symbolic && !matches!(item.kind, ExprKind::Local(_)) {
                    self.finite_constant(item);
                }
            }
        }
        ms
    }

    fn binary(&mut self, op: BinOp, a: &Expr, b: &Expr, len: u64) -> Measure {
        let mut ms = self.operands(&[a, b]).into_iter();
        let (ma, mb) = (ms.next().unwrap_or_default(), ms.next().unwrap_or_default());
        match op {
            BinOp::Add | BinOp::Sub => {
                let reads = ma.reads.iter().zip(&mb.reads).map(|(x, y)| x | y).collect();
                let big = log_add(ma.big, mb.big);
                let mut m = ma.join(&mb, len);
                m.big = big;
                m.reads = reads;
                m
            }
            BinOp::Mul | BinOp::Div => {
                if op == BinOp::Div && ma.symbolic && !mb.symbolic {
                    self.nonzero_divisor(b);
                }
                let inner = match (a.shape, b.shape) {
                    (Shape::Matrix(_, k), Shape::Vector(_) | Shape::Matrix(..)) => k as u64,
                    _ => 1,
                };
                let exponent = ma.exponent.saturating_add(mb.exponent);
                let sums = (inner as f64).log10();
                let (big, small) = if op == BinOp::Mul {
                    (ma.big + mb.big + sums, ma.small + mb.small)
                } else {
                    (ma.big + mb.small, ma.small + mb.big)
                };
                let reads = product_reads(a.shape, &ma.reads, b.shape, &mb.reads);
                let mut m = ma.join(&mb, len.saturating_mul(2 * inner));
                m.exponent = exponent;
                m.big = big;
                m.small = small;
                m.reads = reads;
                m
            }
        }
    }

    fn call(&mut self, f: Builtin, args: &[Expr], e: &Expr) -> Measure {
        let ms = self.operands(&args.iter().collect::<Vec<_>>());
        let mut m = ms.iter().fold(Measure::default(), |acc, m| acc.join(m, 0));
        let n = args.first().map_or(1, |a| a.shape.len()) as u64;
        // Quadratic builtins multiply their arguments' elements two by two.
        let quadratic = match f {
            Builtin::Dcm => Some(9 * 8),
            Builtin::Dot | Builtin::Norm => Some(2 * n),
            Builtin::Cross => Some(9),
            _ => None,
        };
        // Each element of a builtin's value reads at most every element of its arguments.
        let all = ms.iter().fold(0, |a, m| a | m.all_reads());
        let first = ms.first().map_or(&[][..], |m| m.reads.as_slice());
        m.reads = match f {
            Builtin::Transpose => transpose_reads(args.first().map(|a| a.shape), first),
            Builtin::Sqrt
            | Builtin::Sin
            | Builtin::Cos
            | Builtin::Tan
            | Builtin::Exp
            | Builtin::Ln => first.to_vec(),
            _ => vec![all; e.shape.len()],
        };
        match quadratic {
            Some(ops) => {
                m.grow(ops);
                m.exponent = m.exponent.saturating_mul(2);
                m.big = 2.0 * m.big + (n as f64).log10() + 1.0;
                m.small *= 2.0;
            }
            None => m.grow(e.shape.len() as u64),
        }
        m
    }

    /// Reports a constant sub-expression that is not finite.
    fn finite_constant(&mut self, a: &Expr) {
        let Some(value) = eval_in(a, &self.values) else {
            return;
        };
        if let Some(v) = value.data.iter().find(|v| !v.is_finite()) {
            self.diags.push(
                Diagnostic::new(a.span, "constant sub-expression is not finite")
                    .label(format!("evaluates to {v}"))
                    .note("expected a finite number (check for a division by zero, a logarithm of a non-positive number, a square root of a negative number or an overflow)"),
            );
        }
    }

    /// Reports a divisor that is a constant zero.
    fn nonzero_divisor(&mut self, b: &Expr) {
        if eval_in(b, &self.values).is_some_and(|v| v.data.contains(&0.0)) {
            self.diags.push(
                Diagnostic::new(b.span, "division by zero")
                    .label("this divisor is the constant 0")
                    .note("expected a non-zero divisor"),
            );
        }
    }
}

/// The bit of state element `i` (63 for every element past it).
fn bit(i: usize) -> u64 {
    1 << i.min(63)
}

/// `width` elements of `reads` from `start` (nothing read when out of range).
fn select(reads: &[u64], start: usize, width: usize) -> Vec<u64> {
    reads
        .get(start..start + width)
        .map_or_else(|| vec![0; width], <[u64]>::to_vec)
}

/// What each element of `a * b` reads: scalar·any elementwise, and element `(i, j)` of
/// a matrix product every element of row `i` of `a` and of column `j` of `b`.
fn product_reads(sa: Shape, a: &[u64], sb: Shape, b: &[u64]) -> Vec<u64> {
    let first = |v: &[u64]| v.first().copied().unwrap_or(0);
    match (sa, sb) {
        (Shape::Scalar, _) => b.iter().map(|r| r | first(a)).collect(),
        (_, Shape::Scalar) => a.iter().map(|r| r | first(b)).collect(),
        (Shape::Matrix(n, k), Shape::Vector(_)) => (0..n)
            .map(|i| (0..k).fold(0, |acc, l| acc | at(a, i * k + l) | at(b, l)))
            .collect(),
        (Shape::Matrix(n, k), Shape::Matrix(_, p)) => (0..n * p)
            .map(|ij| {
                let (i, j) = (ij / p, ij % p);
                (0..k).fold(0, |acc, l| acc | at(a, i * k + l) | at(b, l * p + j))
            })
            .collect(),
        _ => vec![a.iter().chain(b).fold(0, |x, y| x | y)],
    }
}

fn at(v: &[u64], i: usize) -> u64 {
    v.get(i).copied().unwrap_or(0)
}

fn transpose_reads(shape: Option<Shape>, reads: &[u64]) -> Vec<u64> {
    match shape {
        Some(Shape::Matrix(r, c)) => (0..r * c)
            .map(|ji| {
                let (j, i) = (ji / r, ji % r);
                at(reads, i * c + j)
            })
            .collect(),
        _ => reads.to_vec(),
    }
}

/// `(big, small)` of one constant: `log10 |v|` when it is positive, `-log10 |v|` when
/// negative (0 for 0).
fn magnitude(v: f64) -> (f64, f64) {
    if v == 0.0 || !v.is_finite() {
        return (0.0, 0.0);
    }
    let e = v.abs().log10();
    (e.max(0.0), (-e).max(0.0))
}
