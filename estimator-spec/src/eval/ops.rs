//! Operators and builtins on [`Tensor`] values, with the shape rules of
//! [`model`](crate::model): scalar·any, any·scalar, matrix·vector, matrix·matrix,
//! element-wise `+` and `-` of equal shapes, division by a scalar.
//!
//! `dcm(q)` and `omega(w)` follow MODEL.md to the letter; `skew(v)` is the cross-product
//! matrix, `skew(a) * b = cross(a, b)`.

use crate::model::{BinOp, Builtin, Shape};

use super::{EvalError, Real, Tensor};

fn operand<T>(op: &'static str, args: &[&Tensor<T>]) -> EvalError
where
    T: Real,
{
    EvalError::Operand {
        op,
        shapes: args.iter().map(|t| t.shape()).collect(),
    }
}

/// `a op b`.
pub fn binary<T: Real>(op: BinOp, a: &Tensor<T>, b: &Tensor<T>) -> Result<Tensor<T>, EvalError> {
    match op {
        BinOp::Add => elementwise("+", a, b, |x, y| x + y),
        BinOp::Sub => elementwise("-", a, b, |x, y| x - y),
        BinOp::Mul => mul(a, b),
        BinOp::Div => match b.as_scalar() {
            Some(s) => Ok(a.map(|x| x / s)),
            None => Err(operand("/", &[a, b])),
        },
    }
}

fn elementwise<T: Real>(
    op: &'static str,
    a: &Tensor<T>,
    b: &Tensor<T>,
    f: impl Fn(T, T) -> T,
) -> Result<Tensor<T>, EvalError> {
    if a.shape() != b.shape() {
        return Err(operand(op, &[a, b]));
    }
    let data = a
        .data()
        .iter()
        .zip(b.data())
        .map(|(&x, &y)| f(x, y))
        .collect();
    Ok(Tensor::from_parts(a.shape(), data))
}

fn mul<T: Real>(a: &Tensor<T>, b: &Tensor<T>) -> Result<Tensor<T>, EvalError> {
    if let Some(s) = a.as_scalar() {
        return Ok(b.map(|x| s * x));
    }
    if let Some(s) = b.as_scalar() {
        return Ok(a.map(|x| x * s));
    }
    let (rows, inner, cols, shape) = match (a.shape(), b.shape()) {
        (Shape::Matrix(r, c), Shape::Vector(n)) if c == n && c > 0 => (r, c, 1, Shape::Vector(r)),
        (Shape::Matrix(r, c), Shape::Matrix(n, k)) if c == n && c > 0 => {
            (r, c, k, Shape::Matrix(r, k))
        }
        _ => return Err(operand("*", &[a, b])),
    };
    let (ad, bd) = (a.data(), b.data());
    let mut data = Vec::with_capacity(rows * cols);
    for i in 0..rows {
        for j in 0..cols {
            let mut acc = ad[i * inner] * bd[j];
            for k in 1..inner {
                acc = acc + ad[i * inner + k] * bd[k * cols + j];
            }
            data.push(acc);
        }
    }
    Ok(Tensor::from_parts(shape, data))
}

/// `v[i]` (vector element) or `m[i]` (matrix row).
pub fn index<T: Real>(v: &Tensor<T>, i: usize) -> Result<Tensor<T>, EvalError> {
    let out = EvalError::OutOfRange {
        index: i,
        shape: v.shape(),
    };
    match v.shape() {
        Shape::Vector(n) if i < n => Ok(Tensor::scalar(v.data()[i])),
        Shape::Matrix(r, c) if i < r => Ok(Tensor::from_parts(
            Shape::Vector(c),
            v.data()[i * c..(i + 1) * c].to_vec(),
        )),
        _ => Err(out),
    }
}

/// `m[i, j]`.
pub fn index2<T: Real>(m: &Tensor<T>, i: usize, j: usize) -> Result<Tensor<T>, EvalError> {
    match m.shape() {
        Shape::Matrix(r, c) if i < r && j < c => Ok(Tensor::scalar(m.data()[i * c + j])),
        Shape::Matrix(r, _) if i < r => Err(EvalError::OutOfRange {
            index: j,
            shape: m.shape(),
        }),
        _ => Err(EvalError::OutOfRange {
            index: i,
            shape: m.shape(),
        }),
    }
}

/// `[a, b, ..]`: scalars make a vector, equal-length vectors make matrix rows.
pub fn literal<T: Real>(items: Vec<Tensor<T>>) -> Result<Tensor<T>, EvalError> {
    let bad = |items: &[Tensor<T>]| EvalError::Operand {
        op: "[..]",
        shapes: items.iter().map(Tensor::shape).collect(),
    };
    let shape = match items.first().map(Tensor::shape) {
        Some(Shape::Scalar) => Shape::Vector(items.len()),
        Some(Shape::Vector(n)) => Shape::Matrix(items.len(), n),
        _ => return Err(bad(&items)),
    };
    let first = items[0].shape();
    if items.iter().any(|t| t.shape() != first) {
        return Err(bad(&items));
    }
    let data = items.into_iter().flat_map(Tensor::into_data).collect();
    Ok(Tensor::from_parts(shape, data))
}

/// A builtin call.
pub fn call<T: Real>(f: Builtin, args: &[Tensor<T>]) -> Result<Tensor<T>, EvalError> {
    let refs: Vec<&Tensor<T>> = args.iter().collect();
    let bad = || operand(f.name(), &refs);
    match (f, args) {
        (Builtin::Dcm, [q]) => vec_of::<T, 4>(q).map(dcm).ok_or_else(bad),
        (Builtin::Omega, [w]) => vec_of::<T, 3>(w).map(omega).ok_or_else(bad),
        (Builtin::Skew, [v]) => vec_of::<T, 3>(v).map(skew).ok_or_else(bad),
        (Builtin::Cross, [a, b]) => match (vec_of::<T, 3>(a), vec_of::<T, 3>(b)) {
            (Some(a), Some(b)) => Ok(cross(a, b)),
            _ => Err(bad()),
        },
        (Builtin::Dot, [a, b]) => match (a.shape(), b.shape()) {
            (Shape::Vector(n), Shape::Vector(m)) if n == m && n > 0 => {
                Ok(Tensor::scalar(dot(a, b)))
            }
            _ => Err(bad()),
        },
        (Builtin::Norm, [v]) => match v.shape() {
            Shape::Vector(n) if n > 0 => Ok(Tensor::scalar(dot(v, v).sqrt())),
            _ => Err(bad()),
        },
        (Builtin::Transpose, [m]) => transpose(m).ok_or_else(bad),
        (Builtin::Sqrt, [v]) => Ok(v.map(T::sqrt)),
        (Builtin::Sin, [v]) => Ok(v.map(T::sin)),
        (Builtin::Cos, [v]) => Ok(v.map(T::cos)),
        (Builtin::Tan, [v]) => Ok(v.map(T::tan)),
        (Builtin::Exp, [v]) => Ok(v.map(T::exp)),
        (Builtin::Ln, [v]) => Ok(v.map(T::ln)),
        _ => Err(bad()),
    }
}

fn vec_of<T: Real, const N: usize>(t: &Tensor<T>) -> Option<[T; N]> {
    match t.shape() {
        Shape::Vector(n) if n == N => t.data().try_into().ok(),
        _ => None,
    }
}

fn dot<T: Real>(a: &Tensor<T>, b: &Tensor<T>) -> T {
    let mut terms = a.data().iter().zip(b.data()).map(|(&x, &y)| x * y);
    let first = terms.next().unwrap_or(T::from_f64(0.0));
    terms.fold(first, |acc, t| acc + t)
}

fn matrix<T: Real, const R: usize, const C: usize>(rows: [[T; C]; R]) -> Tensor<T> {
    Tensor::from_parts(Shape::Matrix(R, C), rows.into_iter().flatten().collect())
}

/// C(q) of MODEL.md: rotates NED vectors into body axes.
fn dcm<T: Real>([q0, q1, q2, q3]: [T; 4]) -> Tensor<T> {
    let two = T::from_f64(2.0);
    let (s0, s1, s2, s3) = (q0 * q0, q1 * q1, q2 * q2, q3 * q3);
    matrix([
        [
            s0 + s1 - s2 - s3,
            two * (q1 * q2 + q0 * q3),
            two * (q1 * q3 - q0 * q2),
        ],
        [
            two * (q1 * q2 - q0 * q3),
            s0 - s1 + s2 - s3,
            two * (q2 * q3 + q0 * q1),
        ],
        [
            two * (q1 * q3 + q0 * q2),
            two * (q2 * q3 - q0 * q1),
            s0 - s1 - s2 + s3,
        ],
    ])
}

/// Omega(w) of MODEL.md: `dq/dt = 1/2 Omega(w) q`.
fn omega<T: Real>([p, q, r]: [T; 3]) -> Tensor<T> {
    let z = T::from_f64(0.0);
    matrix([[z, -p, -q, -r], [p, z, r, -q], [q, -r, z, p], [r, q, -p, z]])
}

/// The cross-product matrix: `skew(a) * b = cross(a, b)`.
fn skew<T: Real>([v0, v1, v2]: [T; 3]) -> Tensor<T> {
    let z = T::from_f64(0.0);
    matrix([[z, -v2, v1], [v2, z, -v0], [-v1, v0, z]])
}

fn cross<T: Real>([a0, a1, a2]: [T; 3], [b0, b1, b2]: [T; 3]) -> Tensor<T> {
    Tensor::from_parts(
        Shape::Vector(3),
        vec![a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0],
    )
}

/// Matrix transpose; a vector becomes a one-row matrix.
fn transpose<T: Real>(m: &Tensor<T>) -> Option<Tensor<T>> {
    match m.shape() {
        Shape::Matrix(r, c) => {
            let d = m.data();
            let data = (0..c)
                .flat_map(|j| (0..r).map(move |i| d[i * c + j]))
                .collect();
            Some(Tensor::from_parts(Shape::Matrix(c, r), data))
        }
        Shape::Vector(n) => Some(Tensor::from_parts(Shape::Matrix(1, n), m.data().to_vec())),
        Shape::Scalar => None,
    }
}
