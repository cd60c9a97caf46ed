//! Op counts: a pass over the IR. A function's count is the arithmetic on its nominal
//! path — every row accepted, no state inhibited — split into the filter arithmetic,
//! renormalisation and rejection checks. It is what the printers write on that path (a
//! test holds every printed function's `Ops:` comment to its text).

use std::fmt;

use super::{Cond, FilterIr, Function, Rhs, Stmt};
use crate::sym::{Func, OpCount};

/// Op counts of a function, split the way peers and reviewers need them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FunctionOps {
    /// The filter arithmetic proper.
    pub core: OpCount,
    /// Quaternion renormalisation.
    pub renormalize: OpCount,
    /// Rejection checks (finiteness, positivity, gate).
    pub checks: OpCount,
}

impl std::ops::AddAssign for FunctionOps {
    fn add_assign(&mut self, rhs: FunctionOps) {
        self.core += rhs.core;
        self.renormalize += rhs.renormalize;
        self.checks += rhs.checks;
    }
}

impl fmt::Display for FunctionOps {
    /// `"12 mul, 14 add, 1 div (total 27); renormalisation none; checks 2 mul"`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let or_none = |c: &OpCount| {
            if c.total() == 0 {
                "none".to_owned()
            } else {
                c.to_string()
            }
        };
        write!(
            f,
            "{} (total {}); renormalisation {}; checks {}",
            self.core,
            self.core.total(),
            or_none(&self.renormalize),
            or_none(&self.checks)
        )
    }
}

impl FilterIr {
    /// The op counts of `f` (one of this filter's functions).
    pub fn ops(&self, f: &Function) -> FunctionOps {
        let mut total = FunctionOps::default();
        self.count(&f.body, &mut total);
        total
    }

    fn count(&self, body: &[Stmt], total: &mut FunctionOps) {
        for stmt in body {
            match stmt {
                Stmt::Let { rhs, cost, .. } => {
                    let ops = rhs_ops(rhs);
                    match cost {
                        super::Cost::Core => total.core += ops,
                        super::Cost::Renormalize => total.renormalize += ops,
                        super::Cost::Check => total.checks += ops,
                    }
                }
                Stmt::Update { .. } => total.core.add += 1,
                Stmt::Store { .. } | Stmt::Exit { .. } => {}
                Stmt::Block(inner) | Stmt::RowScope { body: inner, .. } => {
                    self.count(inner, total);
                }
                Stmt::If {
                    cond: Cond::Inhibiting,
                    otherwise,
                    ..
                } => self.count(otherwise, total),
                Stmt::If {
                    cond,
                    then,
                    otherwise,
                } => {
                    // The plausibility test negates its bound (`y >= -b`).
                    if let Cond::Outside(..) = cond {
                        total.checks.neg += 1;
                    }
                    self.count(then, total);
                    self.count(otherwise, total);
                }
                Stmt::CallRow { row, .. } => {
                    if let Some(f) = self.rows.get(*row) {
                        *total += self.ops(f);
                    }
                }
                Stmt::MaskedCorrection { u, .. } => self.masked_ops(u.len(), total),
            }
        }
    }

    /// The shared correction: `x += u·(ν/s)` and `k = u/s` on every state, `P −= u kᵀ`
    /// on every stored entry, then every quaternion block renormalised.
    fn masked_ops(&self, n: usize, total: &mut FunctionOps) {
        total.core.mul += 2 * n + self.stored;
        total.core.add += n + self.stored;
        for &(_, len) in &self.renormalize {
            total.renormalize += renormalize_ops(len);
        }
    }
}

/// `e ← e / √(Σ e²)` on `len` elements.
pub fn renormalize_ops(len: usize) -> OpCount {
    OpCount {
        mul: 2 * len,
        add: len.saturating_sub(1),
        sqrt: 1,
        div: 1,
        ..OpCount::default()
    }
}

fn rhs_ops(rhs: &Rhs) -> OpCount {
    let mut c = OpCount::default();
    match rhs {
        Rhs::Copy(_) | Rhs::Load(_) | Rhs::Select(..) => {}
        Rhs::Neg(_) => c.neg = 1,
        Rhs::Binary(op, ..) => match op {
            super::BinOp::Add | super::BinOp::Sub => c.add = 1,
            super::BinOp::Mul => c.mul = 1,
            super::BinOp::Div => c.div = 1,
        },
        Rhs::Call(f, _) => match f {
            Func::Sqrt => c.sqrt = 1,
            Func::Sin | Func::Cos | Func::Tan => c.trig = 1,
            Func::Exp | Func::Ln => c.explog = 1,
        },
    }
    c
}
