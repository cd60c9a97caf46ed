//! The constant evaluator: computes the value of a typed constant expression (numbers,
//! `pi`, arithmetic, literals, built-in functions) at check time. It never sees states,
//! parameters, inputs, the period or `let`s: the typer refuses them in constants.

use crate::model::{BinOp, Builtin, Expr, ExprKind, Shape};

/// A constant value: its shape and its elements, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Value {
    pub shape: Shape,
    pub data: Vec<f64>,
}

impl Value {
    fn scalar(v: f64) -> Value {
        Value {
            shape: Shape::Scalar,
            data: vec![v],
        }
    }

    fn map(self, f: impl Fn(f64) -> f64) -> Value {
        Value {
            shape: self.shape,
            data: self.data.into_iter().map(f).collect(),
        }
    }

    fn get(&self, i: usize) -> Option<f64> {
        self.data.get(i).copied()
    }
}

/// Evaluates `e`; `None` if it is not constant or its shapes are inconsistent (neither
/// happens for an expression the typer accepted in a constant scope).
pub fn eval(e: &Expr) -> Option<Value> {
    eval_in(e, &[])
}

/// Evaluates `e` where `let` number `i` has the value `lets[i]` (`None`: not constant).
pub fn eval_in(e: &Expr, lets: &[Option<Value>]) -> Option<Value> {
    let eval = |e: &Expr| eval_in(e, lets);
    match &e.kind {
        ExprKind::Num(v) => Some(Value::scalar(*v)),
        ExprKind::State(_) | ExprKind::Param(_) | ExprKind::Input(_) | ExprKind::Period => None,
        ExprKind::Local(i) => lets.get(*i)?.clone(),
        ExprKind::Neg(a) => Some(eval(a)?.map(|v| -v)),
        ExprKind::Binary(op, a, b) => binary(*op, eval(a)?, eval(b)?),
        ExprKind::Pow(a, n) => Some(eval(a)?.map(|v| v.powi(*n))),
        ExprKind::Index(a, i) => {
            let a = eval(a)?;
            match a.shape {
                Shape::Vector(_) => Some(Value::scalar(a.get(*i)?)),
                Shape::Matrix(r, c) if *i < r => Some(Value {
                    shape: Shape::Vector(c),
                    data: a.data.get(i * c..(i + 1) * c)?.to_vec(),
                }),
                _ => None,
            }
        }
        ExprKind::Index2(a, i, j) => {
            let a = eval(a)?;
            match a.shape {
                Shape::Matrix(r, c) if *i < r && *j < c => Some(Value::scalar(a.get(i * c + j)?)),
                _ => None,
            }
        }
        ExprKind::Literal(items) => {
            let values = items.iter().map(eval).collect::<Option<Vec<_>>>()?;
            let data: Vec<f64> = values.iter().flat_map(|v| v.data.iter().copied()).collect();
            (data.len() == e.shape.len()).then_some(Value {
                shape: e.shape,
                data,
            })
        }
        ExprKind::Call(b, args) => {
            let args = args.iter().map(eval).collect::<Option<Vec<_>>>()?;
            call(*b, &args, e.shape)
        }
    }
}

fn binary(op: BinOp, a: Value, b: Value) -> Option<Value> {
    match op {
        BinOp::Add | BinOp::Sub if a.shape == b.shape => {
            let sign = if op == BinOp::Add { 1.0 } else { -1.0 };
            let data = a
                .data
                .iter()
                .zip(&b.data)
                .map(|(x, y)| x + sign * y)
                .collect();
            Some(Value {
                shape: a.shape,
                data,
            })
        }
        BinOp::Div if b.shape == Shape::Scalar => {
            let d = b.get(0)?;
            Some(a.map(|v| v / d))
        }
        BinOp::Mul => match (a.shape, b.shape) {
            (Shape::Scalar, _) => {
                let s = a.get(0)?;
                Some(b.map(|v| s * v))
            }
            (_, Shape::Scalar) => {
                let s = b.get(0)?;
                Some(a.map(|v| v * s))
            }
            (Shape::Matrix(n, m), Shape::Vector(k)) if m == k => Some(Value {
                shape: Shape::Vector(n),
                data: matmul(&a.data, &b.data, n, m, 1)?,
            }),
            (Shape::Matrix(n, m), Shape::Matrix(k, p)) if m == k => Some(Value {
                shape: Shape::Matrix(n, p),
                data: matmul(&a.data, &b.data, n, m, p)?,
            }),
            _ => None,
        },
        _ => None,
    }
}

/// `(n x m) * (m x p)`, row-major.
fn matmul(a: &[f64], b: &[f64], n: usize, m: usize, p: usize) -> Option<Vec<f64>> {
    if a.len() != n * m || b.len() != m * p {
        return None;
    }
    let mut out = vec![0.0; n * p];
    for i in 0..n {
        for j in 0..p {
            out[i * p + j] = (0..m).map(|k| a[i * m + k] * b[k * p + j]).sum();
        }
    }
    Some(out)
}

fn call(b: Builtin, args: &[Value], shape: Shape) -> Option<Value> {
    let data = match (b, args) {
        (Builtin::Dcm, [q]) => dcm(q.data.as_slice().try_into().ok()?).to_vec(),
        (Builtin::Omega, [w]) => omega(w.data.as_slice().try_into().ok()?).to_vec(),
        (Builtin::Skew, [v]) => skew(v.data.as_slice().try_into().ok()?).to_vec(),
        (Builtin::Dot, [x, y]) if x.data.len() == y.data.len() => {
            vec![x.data.iter().zip(&y.data).map(|(a, b)| a * b).sum()]
        }
        (Builtin::Cross, [x, y]) => {
            let (a, b): ([f64; 3], [f64; 3]) = (
                x.data.as_slice().try_into().ok()?,
                y.data.as_slice().try_into().ok()?,
            );
            vec![
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        }
        (Builtin::Norm, [x]) => vec![x.data.iter().map(|v| v * v).sum::<f64>().sqrt()],
        (Builtin::Transpose, [m]) => match m.shape {
            Shape::Matrix(r, c) if m.data.len() == r * c => (0..c)
                .flat_map(|j| (0..r).map(move |i| (i, j)))
                .map(|(i, j)| m.data[i * c + j])
                .collect(),
            _ => return None,
        },
        (Builtin::Sqrt, [x]) => vec![x.get(0)?.sqrt()],
        (Builtin::Sin, [x]) => vec![x.get(0)?.sin()],
        (Builtin::Cos, [x]) => vec![x.get(0)?.cos()],
        (Builtin::Tan, [x]) => vec![x.get(0)?.tan()],
        (Builtin::Exp, [x]) => vec![x.get(0)?.exp()],
        (Builtin::Ln, [x]) => vec![x.get(0)?.ln()],
        _ => return None,
    };
    (data.len() == shape.len()).then_some(Value { shape, data })
}

/// C(q), NED to body (MODEL.md).
fn dcm(q: [f64; 4]) -> [f64; 9] {
    let [q0, q1, q2, q3] = q;
    [
        q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3,
        2.0 * (q1 * q2 + q0 * q3),
        2.0 * (q1 * q3 - q0 * q2),
        2.0 * (q1 * q2 - q0 * q3),
        q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3,
        2.0 * (q2 * q3 + q0 * q1),
        2.0 * (q1 * q3 + q0 * q2),
        2.0 * (q2 * q3 - q0 * q1),
        q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3,
    ]
}

/// Omega(w) with dq/dt = 1/2 Omega(w) q (MODEL.md).
fn omega(w: [f64; 3]) -> [f64; 16] {
    let [p, q, r] = w;
    [
        0.0, -p, -q, -r, //
        p, 0.0, r, -q, //
        q, -r, 0.0, p, //
        r, q, -p, 0.0,
    ]
}

fn skew(v: [f64; 3]) -> [f64; 9] {
    let [x, y, z] = v;
    [0.0, -z, y, z, 0.0, -x, -y, x, 0.0]
}
