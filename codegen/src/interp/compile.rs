//! The IR resolved for execution: every operand a register (constants in registers of
//! their own, filled once), every place an index into the interpreter's flat arrays.

use std::collections::HashMap;

use estimator_core::Scalar;

use crate::ir::{BinOp, Cond, Exit, Function, Operand, ParamRef, Place, Reject, Rhs, Stmt};
use crate::sym::Func;

pub(super) type Reg = u32;

/// Where a load reads.
#[derive(Clone, Copy, Debug)]
pub(super) enum Src {
    State(u32),
    Cov(u32),
    Param(u32),
    Input(u32),
    Measured(u32),
    Dt,
    /// The prediction limit's clock: 0 seconds since the last accepted row, 1 resets.
    Clock(u32),
}

/// A resolved condition.
#[derive(Clone, Copy, Debug)]
pub(super) enum Test {
    NotFinite(Reg),
    NotPositiveFinite(Reg),
    PositiveFinite(Reg),
    Greater(Reg, Reg),
    Outside(Reg, Reg),
    NotWithin(Reg, Reg),
    RowDisabled(u32),
    Inhibiting,
    Inhibited(u32),
}

/// A resolved statement.
#[derive(Clone, Debug)]
pub(super) enum Op {
    Load(Reg, Src),
    Copy(Reg, Reg),
    Neg(Reg, Reg),
    Add(Reg, Reg, Reg),
    Sub(Reg, Reg, Reg),
    Mul(Reg, Reg, Reg),
    Div(Reg, Reg, Reg),
    /// `d = c + a·b`, the product rounded first (a product read once, by the next sum).
    MulAdd(Reg, Reg, Reg, Reg),
    /// `d = c − a·b`.
    SubMul(Reg, Reg, Reg, Reg),
    /// `d = a·b − c`.
    MulSub(Reg, Reg, Reg, Reg),
    /// `P[k] = P[k] − a·b`: the rank-one correction of one entry.
    UpdateCovSubMul(u32, Reg, Reg),
    Call(Func, Reg, Reg),
    /// `d = if test { a } else { b }` (boxed: ops stay small, the hot loop cache-friendly).
    Select(Box<(Reg, Test, Reg, Reg)>),
    StoreState(u32, Reg),
    StoreCov(u32, Reg),
    StoreClock(u32, Reg),
    UpdateState(BinOp, u32, Reg),
    UpdateCov(BinOp, u32, Reg),
    Block(Box<[Op]>),
    If(Box<(Test, Vec<Op>, Vec<Op>)>),
    /// `Ok((nu, s))` or the reason, and the values of the enclosing scope's outputs.
    Exit(Box<ExitOp>),
    RowScope(Box<RowScopeOp>),
    CallRow {
        slot: u32,
        row: u32,
    },
    Masked(Box<MaskedOp>),
}

/// How a row ends: `Ok((nu, s))` or the reason, and the values of its scope's outputs.
#[derive(Clone, Debug)]
pub(super) struct ExitOp {
    pub result: Result<(Reg, Reg), Reject>,
    pub values: Vec<Reg>,
}

/// One row of a vector update: its result slot, the registers its exit binds, its body.
#[derive(Clone, Debug)]
pub(super) struct RowScopeOp {
    pub slot: u32,
    pub outputs: Vec<Reg>,
    pub body: Vec<Op>,
}

/// The shared correction with `u` over every state.
#[derive(Clone, Debug)]
pub(super) struct MaskedOp {
    pub u: Vec<Reg>,
    pub nu_over_s: Reg,
    pub inv_s: Reg,
}

/// A function ready to run: its statements and its register file's initial contents
/// (zeros for locals, then the constants).
#[derive(Clone, Debug)]
pub(super) struct Compiled<S> {
    pub ops: Vec<Op>,
    pub registers: Vec<S>,
    /// Every register the ops name is below `registers.len()` (checked once here; the
    /// executor relies on it to skip bounds checks).
    pub registers_valid: bool,
}

/// Resolves `f`; `param_index` gives each parameter element's slot in the flat
/// parameter vector.
pub(super) fn compile<S: Scalar>(
    f: &Function,
    param_index: &dyn Fn(ParamRef) -> u32,
) -> Compiled<S> {
    let mut c = Compiler {
        registers: vec![S::ZERO; f.locals.len()],
        constants: HashMap::new(),
        param_index,
    };
    let mut ops = c.list(&f.body);
    let mut uses = vec![0u32; c.registers.len()];
    count_reads(&ops, &mut uses);
    fuse_products(&mut ops, &uses, f.locals.len());
    let registers_valid = ops
        .iter()
        .all(|op| op_registers_below(op, c.registers.len()));
    Compiled {
        ops,
        registers: c.registers,
        registers_valid,
    }
}

/// Whether every register `op` (and the ops nested in it) names is below `len`.
fn op_registers_below(op: &Op, len: usize) -> bool {
    reads(op)
        .into_iter()
        .chain(writes(op))
        .all(|r| (r as usize) < len)
        && nested(op)
            .into_iter()
            .all(|list| list.iter().all(|o| op_registers_below(o, len)))
}

/// The registers one op writes itself (a scope's outputs included).
fn writes(op: &Op) -> Vec<Reg> {
    match op {
        Op::Load(d, _)
        | Op::Copy(d, _)
        | Op::Neg(d, _)
        | Op::Call(_, d, _)
        | Op::Add(d, ..)
        | Op::Sub(d, ..)
        | Op::Mul(d, ..)
        | Op::Div(d, ..)
        | Op::MulAdd(d, ..)
        | Op::SubMul(d, ..)
        | Op::MulSub(d, ..) => vec![*d],
        Op::Select(s) => vec![s.0],
        Op::RowScope(r) => r.outputs.clone(),
        _ => Vec::new(),
    }
}

/// The op lists nested in one op.
fn nested(op: &Op) -> Vec<&[Op]> {
    match op {
        Op::Block(inner) => vec![&inner[..]],
        Op::If(b) => vec![&b.1[..], &b.2[..]],
        Op::RowScope(r) => vec![&r.body[..]],
        _ => Vec::new(),
    }
}

struct Compiler<'a, S> {
    registers: Vec<S>,
    constants: HashMap<u64, Reg>,
    param_index: &'a dyn Fn(ParamRef) -> u32,
}

impl<S: Scalar> Compiler<'_, S> {
    fn list(&mut self, list: &[Stmt]) -> Vec<Op> {
        list.iter().map(|s| self.stmt(s)).collect()
    }

    fn reg(&mut self, o: &Operand) -> Reg {
        match *o {
            Operand::Local(l) => l.0,
            Operand::Const(v) => {
                let next = self.registers.len() as Reg;
                let r = *self.constants.entry(v.to_bits()).or_insert(next);
                if r == next {
                    self.registers.push(S::from_f64(v));
                }
                r
            }
        }
    }

    fn stmt(&mut self, s: &Stmt) -> Op {
        match s {
            Stmt::Let { dst, rhs, .. } => self.let_(dst.0, rhs),
            Stmt::Store { place, value } => {
                let v = self.reg(value);
                match *place {
                    Place::State(i) => Op::StoreState(i as u32, v),
                    Place::Cov(k) => Op::StoreCov(k as u32, v),
                    Place::Since => Op::StoreClock(0, v),
                    Place::Resets => Op::StoreClock(1, v),
                    _ => Op::Block(Box::new([])),
                }
            }
            Stmt::Update { place, op, value } => {
                let v = self.reg(value);
                match *place {
                    Place::State(i) => Op::UpdateState(*op, i as u32, v),
                    Place::Cov(k) => Op::UpdateCov(*op, k as u32, v),
                    _ => Op::Block(Box::new([])),
                }
            }
            Stmt::Block(b) => Op::Block(self.list(b).into_boxed_slice()),
            Stmt::If {
                cond,
                then,
                otherwise,
            } => {
                let t = self.test(cond);
                Op::If(Box::new((t, self.list(then), self.list(otherwise))))
            }
            Stmt::Exit { exit, values } => {
                let result = match exit {
                    Exit::Accept { nu, s } => Ok((self.reg(nu), self.reg(s))),
                    Exit::Reject(r) => Err(*r),
                };
                Op::Exit(Box::new(ExitOp {
                    result,
                    values: values.iter().map(|v| self.reg(v)).collect(),
                }))
            }
            Stmt::RowScope {
                slot,
                outputs,
                body,
                ..
            } => Op::RowScope(Box::new(RowScopeOp {
                slot: *slot as u32,
                outputs: outputs.iter().map(|l| l.0).collect(),
                body: self.list(body),
            })),
            Stmt::CallRow { slot, row } => Op::CallRow {
                slot: *slot as u32,
                row: *row as u32,
            },
            Stmt::MaskedCorrection {
                u,
                nu_over_s,
                inv_s,
            } => Op::Masked(Box::new(MaskedOp {
                u: u.iter().map(|o| self.reg(o)).collect(),
                nu_over_s: self.reg(nu_over_s),
                inv_s: self.reg(inv_s),
            })),
        }
    }

    fn let_(&mut self, dst: Reg, rhs: &Rhs) -> Op {
        match rhs {
            Rhs::Copy(a) => Op::Copy(dst, self.reg(a)),
            Rhs::Load(place) => Op::Load(dst, self.src(place)),
            Rhs::Neg(a) => Op::Neg(dst, self.reg(a)),
            Rhs::Binary(op, a, b) => {
                let (a, b) = (self.reg(a), self.reg(b));
                match op {
                    BinOp::Add => Op::Add(dst, a, b),
                    BinOp::Sub => Op::Sub(dst, a, b),
                    BinOp::Mul => Op::Mul(dst, a, b),
                    BinOp::Div => Op::Div(dst, a, b),
                }
            }
            Rhs::Call(f, a) => Op::Call(*f, dst, self.reg(a)),
            Rhs::Select(c, a, b) => {
                let t = self.test(c);
                let (a, b) = (self.reg(a), self.reg(b));
                Op::Select(Box::new((dst, t, a, b)))
            }
        }
    }

    fn src(&self, p: &Place) -> Src {
        match *p {
            Place::State(i) => Src::State(i as u32),
            Place::Cov(k) => Src::Cov(k as u32),
            Place::Param(r) => Src::Param((self.param_index)(r)),
            Place::Input(k) => Src::Input(k as u32),
            Place::Measured(k) => Src::Measured(k as u32),
            Place::Dt => Src::Dt,
            Place::Since => Src::Clock(0),
            Place::Resets => Src::Clock(1),
        }
    }

    fn test(&mut self, c: &Cond) -> Test {
        match c {
            Cond::NotFinite(a) => Test::NotFinite(self.reg(a)),
            Cond::NotPositiveFinite(a) => Test::NotPositiveFinite(self.reg(a)),
            Cond::PositiveFinite(a) => Test::PositiveFinite(self.reg(a)),
            Cond::Greater(a, b) => Test::Greater(self.reg(a), self.reg(b)),
            Cond::Outside(y, b) => Test::Outside(self.reg(y), self.reg(b)),
            Cond::NotWithin(a, b) => Test::NotWithin(self.reg(a), self.reg(b)),
            Cond::RowDisabled(r) => Test::RowDisabled(*r as u32),
            Cond::Inhibiting => Test::Inhibiting,
            Cond::Inhibited(i) => Test::Inhibited(*i as u32),
        }
    }
}

/// Adds one to `uses[r]` for every register `r` the ops (nested ones included) read.
fn count_reads(ops: &[Op], uses: &mut [u32]) {
    for op in ops {
        for r in reads(op) {
            if let Some(u) = uses.get_mut(r as usize) {
                *u += 1;
            }
        }
        for list in nested(op) {
            count_reads(list, uses);
        }
    }
}

/// The registers one op reads itself (not those of its nested lists).
fn reads(op: &Op) -> Vec<Reg> {
    let test = |t: &Test| match *t {
        Test::NotFinite(a) | Test::NotPositiveFinite(a) | Test::PositiveFinite(a) => vec![a],
        Test::Greater(a, b) | Test::Outside(a, b) | Test::NotWithin(a, b) => vec![a, b],
        Test::RowDisabled(_) | Test::Inhibiting | Test::Inhibited(_) => Vec::new(),
    };
    match op {
        Op::Copy(_, a) | Op::Neg(_, a) | Op::Call(_, _, a) => vec![*a],
        Op::Add(_, a, b) | Op::Sub(_, a, b) | Op::Mul(_, a, b) | Op::Div(_, a, b) => vec![*a, *b],
        Op::MulAdd(_, a, b, c) | Op::SubMul(_, a, b, c) | Op::MulSub(_, a, b, c) => {
            vec![*a, *b, *c]
        }
        Op::UpdateCovSubMul(_, a, b) => vec![*a, *b],
        Op::Select(s) => {
            let mut v = test(&s.1);
            v.extend([s.2, s.3]);
            v
        }
        Op::StoreState(_, a)
        | Op::StoreCov(_, a)
        | Op::StoreClock(_, a)
        | Op::UpdateState(_, _, a)
        | Op::UpdateCov(_, _, a) => {
            vec![*a]
        }
        Op::If(b) => test(&b.0),
        Op::Exit(e) => {
            let (r, values) = (&e.result, &e.values);
            let mut v = values.clone();
            if let Ok((nu, s)) = r {
                v.extend([*nu, *s]);
            }
            v
        }
        Op::Masked(m) => {
            let mut v = m.u.clone();
            v.extend([m.nu_over_s, m.inv_s]);
            v
        }
        Op::Load(..) | Op::Block(_) | Op::RowScope(_) | Op::CallRow { .. } => Vec::new(),
    }
}

/// Fuses a product read only by the next op of its list into that op: fewer dispatches,
/// the same operations (the product is rounded, then summed).
fn fuse_products(ops: &mut Vec<Op>, uses: &[u32], locals: usize) {
    for op in ops.iter_mut() {
        match op {
            Op::Block(inner) => {
                let mut list = std::mem::take(inner).into_vec();
                fuse_products(&mut list, uses, locals);
                *inner = list.into_boxed_slice();
            }
            Op::RowScope(r) => {
                fuse_products(&mut r.body, uses, locals);
            }
            Op::If(b) => {
                fuse_products(&mut b.1, uses, locals);
                fuse_products(&mut b.2, uses, locals);
            }
            _ => {}
        }
    }
    let mut out = Vec::with_capacity(ops.len());
    let mut iter = std::mem::take(ops).into_iter().peekable();
    while let Some(op) = iter.next() {
        if let Op::Mul(t, a, b) = op {
            let once = (t as usize) < locals && uses.get(t as usize) == Some(&1);
            if let (true, Some(next)) = (once, iter.peek()) {
                if let Some(fused) = fused_with(t, a, b, next) {
                    iter.next();
                    out.push(fused);
                    continue;
                }
            }
        }
        out.push(op);
    }
    *ops = out;
}

/// `next` with the product `t = a·b` folded in, if `next` reads `t` in a fusable place.
fn fused_with(t: Reg, a: Reg, b: Reg, next: &Op) -> Option<Op> {
    match *next {
        Op::Add(d, x, y) if y == t && x != t => Some(Op::MulAdd(d, a, b, x)),
        Op::Add(d, x, y) if x == t && y != t => Some(Op::MulAdd(d, a, b, y)),
        Op::Sub(d, x, y) if y == t && x != t => Some(Op::SubMul(d, a, b, x)),
        Op::Sub(d, x, y) if x == t && y != t => Some(Op::MulSub(d, a, b, y)),
        Op::UpdateCov(BinOp::Sub, k, v) if v == t => Some(Op::UpdateCovSubMul(k, a, b)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    /// An op is three registers and a tag: the executed program stays small in cache.
    #[test]
    fn ops_are_small() {
        assert!(std::mem::size_of::<super::Op>() <= 24);
    }
}
