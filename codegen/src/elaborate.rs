//! Elaboration: the checked spec's tensor expressions lowered element by element onto the
//! scalar expression DAG, with one symbol per state element, parameter element, input
//! element and the sample period. The result is the symbolic model `f(x)`, `h_i(x)` that
//! the Jacobians and the filter programs are built from.

use estimator_spec::model::{BinOp, Builtin, Estimator, Expr, ExprKind, Let, Shape};

use crate::sym::{ExprId, Func, Graph, SymbolId};

/// A tensor of scalar expressions, row-major.
#[derive(Clone, Debug)]
struct Tensor {
    shape: Shape,
    data: Vec<ExprId>,
}

impl Tensor {
    fn scalar(e: ExprId) -> Self {
        Tensor {
            shape: Shape::Scalar,
            data: vec![e],
        }
    }
}

/// The symbols standing for the model's runtime values, each flat in declaration order.
#[derive(Clone, Debug)]
pub struct Symbols {
    /// One symbol per state element, in state-vector order.
    pub states: Vec<ExprId>,
    /// One symbol per parameter element (flat, row-major within each parameter); a
    /// constant for the elements of fixed parameters.
    pub params: Vec<ExprId>,
    /// One symbol per input element.
    pub inputs: Vec<ExprId>,
    /// The sample period.
    pub dt: ExprId,
}

/// A spec expressed in the DAG: the next-state function and every measurement row.
pub struct SymbolicModel {
    pub graph: Graph,
    pub symbols: Symbols,
    /// `f(x)`: the next value of every state element (unlisted blocks: the element itself).
    pub next_state: Vec<ExprId>,
    /// `h(x)`: per measurement, one expression per row.
    pub measurements: Vec<Vec<ExprId>>,
}

/// A sparse Jacobian row: `(column, derivative)` for the structurally non-zero entries only,
/// in increasing column order.
pub type SparseRow = Vec<(usize, ExprId)>;

impl SymbolicModel {
    /// Elaborates a checked spec.
    pub fn new(spec: &Estimator) -> Self {
        Self::with_fixed(spec, &[])
    }

    /// Elaborates a checked spec with some parameters (indices into `spec.params`) fixed
    /// at their defaults: they become constants, so zero-skipping sees through them
    /// (an identity gain matrix costs nothing).
    pub fn with_fixed(spec: &Estimator, fixed: &[usize]) -> Self {
        let mut graph = Graph::new();
        let states = spec
            .states
            .iter()
            .flat_map(|s| (0..s.len()).map(move |i| s.element_name(i)))
            .collect::<Vec<_>>()
            .iter()
            .map(|name| graph.symbol(name))
            .collect::<Vec<_>>();
        let mut params = Vec::new();
        for (k, p) in spec.params.iter().enumerate() {
            if fixed.contains(&k) {
                params.extend(p.default.iter().map(|&v| graph.constant(v)));
                continue;
            }
            for i in 0..p.ty.len() {
                let name = if p.ty.len() == 1 {
                    p.name.clone()
                } else {
                    format!("{}_{}", p.name, i)
                };
                params.push(graph.symbol(&name));
            }
        }
        let mut inputs = Vec::new();
        for u in &spec.inputs {
            for i in 0..u.ty.len() {
                let name = if u.ty.len() == 1 {
                    u.name.clone()
                } else {
                    format!("{}_{}", u.name, i)
                };
                inputs.push(graph.symbol(&name));
            }
        }
        let dt = graph.symbol(&spec.period.name);
        let symbols = Symbols {
            states,
            params,
            inputs,
            dt,
        };

        let mut next_state = symbols.states.clone();
        let mut measurements = Vec::with_capacity(spec.measurements.len());
        {
            let mut cx = Elaborator {
                spec,
                graph: &mut graph,
                symbols: &symbols,
                param_offsets: spec.param_offsets(),
                input_offsets: spec.input_offsets(),
                locals: Vec::new(),
            };
            cx.bind_lets(&spec.process.lets);
            for t in &spec.process.transitions {
                let value = cx.expr(&t.value);
                let offset = spec.states[t.state].offset;
                for (i, e) in value.data.into_iter().enumerate() {
                    next_state[offset + i] = e;
                }
            }
            for m in &spec.measurements {
                cx.locals.clear();
                cx.bind_lets(&m.lets);
                measurements.push(cx.expr(&m.model).data);
            }
        }
        SymbolicModel {
            graph,
            symbols,
            next_state,
            measurements,
        }
    }

    /// The symbol ids of the state elements, in state-vector order.
    pub fn state_symbol_ids(&self) -> Vec<SymbolId> {
        self.symbols
            .states
            .iter()
            .map(|&e| self.graph.symbol_id(e).expect("state symbols are symbols"))
            .collect()
    }

    /// Sparse Jacobian of `exprs` with respect to the state: one row per expression, only
    /// the structurally non-zero entries.
    pub fn state_jacobian(&mut self, exprs: &[ExprId]) -> Vec<SparseRow> {
        let ids = self.state_symbol_ids();
        let column_of = |s: SymbolId| ids.iter().position(|&id| id == s);
        exprs
            .iter()
            .map(|&e| {
                let mut row = Vec::new();
                let deps = self.graph.depends_on(e);
                let mut cols: Vec<usize> = deps.into_iter().filter_map(column_of).collect();
                cols.sort_unstable();
                for col in cols {
                    let d = self.graph.diff(e, ids[col]);
                    if !self.graph.is_zero(d) {
                        row.push((col, d));
                    }
                }
                row
            })
            .collect()
    }

    /// The process Jacobian F = ∂f/∂x, sparse by rows.
    pub fn process_jacobian(&mut self) -> Vec<SparseRow> {
        let f = self.next_state.clone();
        self.state_jacobian(&f)
    }

    /// The measurement Jacobian H = ∂h/∂x of measurement `m`, sparse by rows.
    pub fn measurement_jacobian(&mut self, m: usize) -> Vec<SparseRow> {
        let h = self.measurements[m].clone();
        self.state_jacobian(&h)
    }
}

struct Elaborator<'a> {
    spec: &'a Estimator,
    graph: &'a mut Graph,
    symbols: &'a Symbols,
    param_offsets: Vec<usize>,
    input_offsets: Vec<usize>,
    locals: Vec<Tensor>,
}

impl Elaborator<'_> {
    fn bind_lets(&mut self, lets: &[Let]) {
        for l in lets {
            let t = self.expr(&l.value);
            self.locals.push(t);
        }
    }

    fn slice(&self, all: &[ExprId], offset: usize, shape: Shape) -> Tensor {
        Tensor {
            shape,
            data: all[offset..offset + shape.len()].to_vec(),
        }
    }

    fn expr(&mut self, e: &Expr) -> Tensor {
        match &e.kind {
            ExprKind::Num(v) => Tensor::scalar(self.graph.constant(*v)),
            ExprKind::State(i) => {
                let s = &self.spec.states[*i];
                self.slice(&self.symbols.states, s.offset, e.shape)
            }
            ExprKind::Param(i) => self.slice(&self.symbols.params, self.param_offsets[*i], e.shape),
            ExprKind::Input(i) => self.slice(&self.symbols.inputs, self.input_offsets[*i], e.shape),
            ExprKind::Period => Tensor::scalar(self.symbols.dt),
            ExprKind::Local(i) => self.locals[*i].clone(),
            ExprKind::Neg(a) => {
                let a = self.expr(a);
                self.map(a, |g, x| g.neg(x))
            }
            ExprKind::Binary(op, a, b) => {
                let a = self.expr(a);
                let b = self.expr(b);
                self.binary(*op, a, b, e.shape)
            }
            ExprKind::Pow(a, n) => {
                let a = self.expr(a);
                let n = *n;
                self.map(a, |g, x| g.powi(x, n))
            }
            ExprKind::Index(a, i) => {
                let a = self.expr(a);
                match a.shape {
                    Shape::Matrix(_, c) => Tensor {
                        shape: Shape::Vector(c),
                        data: a.data[i * c..(i + 1) * c].to_vec(),
                    },
                    _ => Tensor::scalar(a.data[*i]),
                }
            }
            ExprKind::Index2(a, i, j) => {
                let a = self.expr(a);
                let cols = match a.shape {
                    Shape::Matrix(_, c) => c,
                    _ => 1,
                };
                Tensor::scalar(a.data[i * cols + j])
            }
            ExprKind::Literal(items) => {
                let mut data = Vec::new();
                for item in items {
                    data.extend(self.expr(item).data);
                }
                Tensor {
                    shape: e.shape,
                    data,
                }
            }
            ExprKind::Call(f, args) => {
                let args: Vec<Tensor> = args.iter().map(|a| self.expr(a)).collect();
                self.call(*f, args, e.shape)
            }
        }
    }

    fn map(&mut self, a: Tensor, mut f: impl FnMut(&mut Graph, ExprId) -> ExprId) -> Tensor {
        let data = a.data.iter().map(|&x| f(self.graph, x)).collect();
        Tensor {
            shape: a.shape,
            data,
        }
    }

    fn binary(&mut self, op: BinOp, a: Tensor, b: Tensor, shape: Shape) -> Tensor {
        let g = &mut *self.graph;
        let data = match op {
            BinOp::Add => zip(&a.data, &b.data, |x, y| g.add(x, y)),
            BinOp::Sub => zip(&a.data, &b.data, |x, y| g.sub(x, y)),
            BinOp::Div => {
                let d = b.data[0];
                a.data.iter().map(|&x| g.div(x, d)).collect()
            }
            BinOp::Mul => match (a.shape, b.shape) {
                (Shape::Scalar, _) => b.data.iter().map(|&y| g.mul(a.data[0], y)).collect(),
                (_, Shape::Scalar) => a.data.iter().map(|&x| g.mul(x, b.data[0])).collect(),
                (Shape::Matrix(r, k), Shape::Vector(_)) => matmul(g, &a.data, &b.data, r, k, 1),
                (Shape::Matrix(r, k), Shape::Matrix(_, c)) => matmul(g, &a.data, &b.data, r, k, c),
                // The checker rejects every other combination.
                _ => Vec::new(),
            },
        };
        Tensor { shape, data }
    }

    fn call(&mut self, f: Builtin, args: Vec<Tensor>, shape: Shape) -> Tensor {
        let g = &mut *self.graph;
        let a = &args[0].data;
        let data = match f {
            Builtin::Dcm => dcm(g, a),
            Builtin::Omega => omega(g, a),
            Builtin::Skew => skew(g, a),
            Builtin::Dot => {
                let products: Vec<ExprId> = zip(a, &args[1].data, |x, y| g.mul(x, y));
                vec![g.sum(&products)]
            }
            Builtin::Cross => {
                let b = &args[1].data;
                let c = |g: &mut Graph, i: usize, j: usize| {
                    let l = g.mul(a[i], b[j]);
                    let r = g.mul(a[j], b[i]);
                    g.sub(l, r)
                };
                vec![c(g, 1, 2), c(g, 2, 0), c(g, 0, 1)]
            }
            Builtin::Norm => {
                let squares: Vec<ExprId> = a.iter().map(|&x| g.powi(x, 2)).collect();
                let s = g.sum(&squares);
                vec![g.func(Func::Sqrt, s)]
            }
            Builtin::Transpose => {
                let (r, c) = match args[0].shape {
                    Shape::Matrix(r, c) => (r, c),
                    _ => (1, a.len()),
                };
                let mut out = Vec::with_capacity(r * c);
                for j in 0..c {
                    for i in 0..r {
                        out.push(a[i * c + j]);
                    }
                }
                out
            }
            Builtin::Sqrt => vec![g.func(Func::Sqrt, a[0])],
            Builtin::Sin => vec![g.func(Func::Sin, a[0])],
            Builtin::Cos => vec![g.func(Func::Cos, a[0])],
            Builtin::Tan => vec![g.func(Func::Tan, a[0])],
            Builtin::Exp => vec![g.func(Func::Exp, a[0])],
            Builtin::Ln => vec![g.func(Func::Ln, a[0])],
        };
        Tensor { shape, data }
    }
}

fn zip(a: &[ExprId], b: &[ExprId], mut f: impl FnMut(ExprId, ExprId) -> ExprId) -> Vec<ExprId> {
    a.iter().zip(b).map(|(&x, &y)| f(x, y)).collect()
}

/// `(r x k) · (k x c)`, row-major.
fn matmul(g: &mut Graph, a: &[ExprId], b: &[ExprId], r: usize, k: usize, c: usize) -> Vec<ExprId> {
    let mut out = Vec::with_capacity(r * c);
    for i in 0..r {
        for j in 0..c {
            let terms: Vec<ExprId> = (0..k).map(|l| g.mul(a[i * k + l], b[l * c + j])).collect();
            out.push(g.sum(&terms));
        }
    }
    out
}

/// C(q) of MODEL.md: rotates NED vectors into body axes.
fn dcm(g: &mut Graph, q: &[ExprId]) -> Vec<ExprId> {
    let (q0, q1, q2, q3) = (q[0], q[1], q[2], q[3]);
    let sq = |g: &mut Graph, x| g.powi(x, 2);
    let (s0, s1, s2, s3) = (sq(g, q0), sq(g, q1), sq(g, q2), sq(g, q3));
    let two = g.constant(2.0);
    // 2 (a b ± c d)
    let twice = |g: &mut Graph, a, b, c, d, plus: bool| {
        let ab = g.mul(a, b);
        let cd = g.mul(c, d);
        let s = if plus { g.add(ab, cd) } else { g.sub(ab, cd) };
        g.mul(two, s)
    };
    let c01 = twice(g, q1, q2, q0, q3, true);
    let c02 = twice(g, q1, q3, q0, q2, false);
    let c10 = twice(g, q1, q2, q0, q3, false);
    let c12 = twice(g, q2, q3, q0, q1, true);
    let c20 = twice(g, q1, q3, q0, q2, true);
    let c21 = twice(g, q2, q3, q0, q1, false);
    let diag = |g: &mut Graph, plus: [bool; 3]| {
        let terms = [s1, s2, s3];
        let mut acc = s0;
        for (t, p) in terms.into_iter().zip(plus) {
            acc = if p { g.add(acc, t) } else { g.sub(acc, t) };
        }
        acc
    };
    let c00 = diag(g, [true, false, false]);
    let c11 = diag(g, [false, true, false]);
    let c22 = diag(g, [false, false, true]);
    vec![c00, c01, c02, c10, c11, c12, c20, c21, c22]
}

/// Omega(w) of MODEL.md: `dq/dt = 1/2 Omega(w) q`.
fn omega(g: &mut Graph, w: &[ExprId]) -> Vec<ExprId> {
    let z = g.zero();
    let (p, q, r) = (w[0], w[1], w[2]);
    let (np, nq, nr) = (g.neg(p), g.neg(q), g.neg(r));
    vec![
        z, np, nq, nr, //
        p, z, r, nq, //
        q, nr, z, p, //
        r, q, np, z,
    ]
}

/// The cross-product matrix: `skew(a) * b = cross(a, b)`.
fn skew(g: &mut Graph, v: &[ExprId]) -> Vec<ExprId> {
    let z = g.zero();
    let (x, y, w) = (v[0], v[1], v[2]);
    let (nx, ny, nw) = (g.neg(x), g.neg(y), g.neg(w));
    vec![
        z, nw, y, //
        w, z, nx, //
        ny, x, z,
    ]
}
