//! The tree walker: evaluates typed expressions against flat state, parameter and input
//! vectors, with the `let`s of the enclosing block evaluated in order.

use crate::model::{Estimator, Expr, ExprKind, Let, Shape};

use super::{ops, EvalError, Real, Tensor};

/// Everything an expression can refer to.
pub struct Context<'a, T> {
    model: &'a Estimator,
    x: &'a [T],
    params: &'a [T],
    inputs: &'a [T],
    param_offsets: Vec<usize>,
    input_offsets: Vec<usize>,
    /// The sample period (its nominal value in measurement models).
    dt: T,
    /// Values of the `let`s evaluated so far.
    locals: Vec<Tensor<T>>,
}

fn check_len(what: &'static str, expected: usize, found: usize) -> Result<(), EvalError> {
    if expected == found {
        Ok(())
    } else {
        Err(EvalError::Length {
            what,
            expected,
            found,
        })
    }
}

/// The `len` elements of `data` from `offset`, as a value of `shape`.
fn slice<T: Real>(data: &[T], offset: usize, shape: Shape) -> Result<Tensor<T>, EvalError> {
    let part = data
        .get(offset..offset + shape.len())
        .ok_or(EvalError::UnknownIndex {
            what: "offset",
            index: offset,
        })?;
    Tensor::new(shape, part.to_vec())
}

impl<'a, T: Real> Context<'a, T> {
    pub fn new(
        model: &'a Estimator,
        x: &'a [T],
        params: &'a [T],
        inputs: &'a [T],
        dt: T,
    ) -> Result<Self, EvalError> {
        check_len("state", model.state_len(), x.len())?;
        check_len("parameter", model.param_len(), params.len())?;
        check_len("input", model.input_len(), inputs.len())?;
        Ok(Context {
            model,
            x,
            params,
            inputs,
            param_offsets: model.param_offsets(),
            input_offsets: model.input_offsets(),
            dt,
            locals: Vec::new(),
        })
    }

    /// Evaluates `lets` in order; each may refer to the earlier ones.
    pub fn eval_lets(&mut self, lets: &[Let]) -> Result<(), EvalError> {
        self.locals.clear();
        for l in lets {
            let v = self.eval(&l.value)?;
            self.locals.push(v);
        }
        Ok(())
    }

    /// Evaluates `e` and checks the result has the shape the node declares.
    pub fn eval(&self, e: &Expr) -> Result<Tensor<T>, EvalError> {
        let v = self.eval_kind(&e.kind)?;
        if v.shape() != e.shape {
            return Err(EvalError::ShapeMismatch {
                context: format!("expression at bytes {}..{}", e.span.start, e.span.end),
                expected: e.shape,
                found: v.shape(),
            });
        }
        Ok(v)
    }

    fn eval_kind(&self, kind: &ExprKind) -> Result<Tensor<T>, EvalError> {
        let m = self.model;
        match kind {
            ExprKind::Num(v) => Ok(Tensor::scalar(T::from_f64(*v))),
            ExprKind::State(i) => {
                let b = m.states.get(*i).ok_or(EvalError::UnknownIndex {
                    what: "state",
                    index: *i,
                })?;
                slice(self.x, b.offset, b.ty.shape())
            }
            ExprKind::Param(i) => {
                let (p, off) = m.params.get(*i).zip(self.param_offsets.get(*i)).ok_or(
                    EvalError::UnknownIndex {
                        what: "parameter",
                        index: *i,
                    },
                )?;
                slice(self.params, *off, p.ty.shape())
            }
            ExprKind::Input(i) => {
                let (inp, off) = m.inputs.get(*i).zip(self.input_offsets.get(*i)).ok_or(
                    EvalError::UnknownIndex {
                        what: "input",
                        index: *i,
                    },
                )?;
                slice(self.inputs, *off, inp.ty.shape())
            }
            ExprKind::Period => Ok(Tensor::scalar(self.dt)),
            ExprKind::Local(i) => self.locals.get(*i).cloned().ok_or(EvalError::UnknownIndex {
                what: "local",
                index: *i,
            }),
            ExprKind::Neg(a) => Ok(self.eval(a)?.map(|v| -v)),
            ExprKind::Binary(op, a, b) => ops::binary(*op, &self.eval(a)?, &self.eval(b)?),
            ExprKind::Pow(a, n) => Ok(self.eval(a)?.map(|v| v.powi(*n))),
            ExprKind::Index(a, i) => ops::index(&self.eval(a)?, *i),
            ExprKind::Index2(a, i, j) => ops::index2(&self.eval(a)?, *i, *j),
            ExprKind::Literal(items) => {
                let items = items
                    .iter()
                    .map(|e| self.eval(e))
                    .collect::<Result<Vec<_>, _>>()?;
                ops::literal(items)
            }
            ExprKind::Call(f, args) => {
                let args = args
                    .iter()
                    .map(|e| self.eval(e))
                    .collect::<Result<Vec<_>, _>>()?;
                ops::call(*f, &args)
            }
        }
    }
}
