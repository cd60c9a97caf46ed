//! Execution: the interpreter's memory and the statement loop. Each operation is the one
//! the printed code performs ([`estimator_core::Scalar`]'s arithmetic and functions).

use estimator_core::correct::{correct_masked, Layout};
use estimator_core::filter::RowResult;
use estimator_core::mask::{bit, is_empty};
use estimator_core::{Innovation, Reject, Scalar};

use super::compile::{Op, Reg, Src, Test};
use super::Interpreter;
use crate::ir::BinOp;
use crate::sym::Func;

/// The filter's mutable state, and scratch of fixed size.
#[derive(Clone, Debug)]
pub(super) struct Memory<S> {
    pub x: Vec<S>,
    pub p: Vec<S>,
    pub params: Vec<S>,
    pub inputs: Vec<S>,
    pub inhibit: Vec<u64>,
    pub rows: Vec<u64>,
    /// The prediction limit's clock: seconds since the last accepted row, resets.
    pub clock: [S; 2],
    u: Vec<S>,
    k: Vec<S>,
}

impl<S: Scalar> Memory<S> {
    pub(super) fn new(n: usize, stored: usize, params: Vec<S>, inputs: usize, rows: usize) -> Self {
        let mut row_bits = vec![0u64; rows.div_ceil(64).max(1)];
        for r in 0..rows {
            set_bit(&mut row_bits, r, true);
        }
        Memory {
            x: vec![S::ZERO; n],
            p: vec![S::ZERO; stored],
            params,
            inputs: vec![S::ZERO; inputs],
            inhibit: vec![0; n.div_ceil(64).max(1)],
            rows: row_bits,
            clock: [S::ZERO; 2],
            u: vec![S::ZERO; n],
            k: vec![S::ZERO; n],
        }
    }

    /// Copies the call's inputs (missing ones zero, extra ones ignored).
    pub(super) fn set_inputs(&mut self, inputs: &[S]) {
        for (k, slot) in self.inputs.iter_mut().enumerate() {
            *slot = inputs.get(k).copied().unwrap_or(S::ZERO);
        }
    }
}

pub(super) fn set_bit(bits: &mut [u64], i: usize, on: bool) {
    if let Some(w) = bits.get_mut(i / 64) {
        if on {
            *w |= 1 << (i % 64);
        } else {
            *w &= !(1 << (i % 64));
        }
    }
}

/// What a call reads besides memory: the measured values and the period.
pub(super) struct Call<'a, S> {
    measured: &'a [S],
    dt: S,
}

impl<'a, S: Scalar> Call<'a, S> {
    pub(super) fn new(measured: &'a [S], dt: S) -> Self {
        Call { measured, dt }
    }
}

/// How a statement list ended.
enum Flow<'a> {
    Next,
    Exit(Result<(Reg, Reg), Reject>, &'a [Reg]),
}

impl<S: Scalar> Interpreter<S> {
    /// Runs function `f`; a row function's result, `None` for the others (a vector
    /// update's results go to `results`).
    pub(super) fn run(
        &mut self,
        f: usize,
        call: &Call<'_, S>,
        results: &mut [RowResult<S>],
    ) -> Option<RowResult<S>> {
        let model = std::sync::Arc::clone(&self.model);
        let compiled = model.functions.get(f)?;
        let mut file = std::mem::take(&mut self.registers[f]);
        if file.len() != compiled.registers.len() || !compiled.registers_valid {
            self.registers[f] = file;
            return None;
        }
        // SAFETY: `registers_valid`: every register of `compiled.ops` is below the length
        // of its initial register file, which `file` is a copy of (same length).
        let mut regs = unsafe { Regs::new(&mut file) };
        let flow = self.list(&compiled.ops, &mut regs, call, results);
        let out = match flow {
            Flow::Next => None,
            Flow::Exit(r, _) => Some(outcome(r, &regs)),
        };
        self.registers[f] = file;
        out
    }

    fn list<'a>(
        &mut self,
        ops: &'a [Op],
        regs: &mut Regs<'_, S>,
        call: &Call<'_, S>,
        results: &mut [RowResult<S>],
    ) -> Flow<'a> {
        for op in ops {
            match op {
                Op::Load(d, src) => regs.set(*d, self.load(*src, call)),
                Op::Copy(d, a) => regs.set(*d, regs.get(*a)),
                Op::Neg(d, a) => regs.set(*d, -regs.get(*a)),
                Op::Add(d, a, b) => regs.set(*d, regs.get(*a) + regs.get(*b)),
                Op::Sub(d, a, b) => regs.set(*d, regs.get(*a) - regs.get(*b)),
                Op::Mul(d, a, b) => regs.set(*d, regs.get(*a) * regs.get(*b)),
                Op::Div(d, a, b) => regs.set(*d, regs.get(*a) / regs.get(*b)),
                Op::MulAdd(d, a, b, c) => {
                    let product = regs.get(*a) * regs.get(*b);
                    regs.set(*d, regs.get(*c) + product);
                }
                Op::SubMul(d, a, b, c) => {
                    let product = regs.get(*a) * regs.get(*b);
                    regs.set(*d, regs.get(*c) - product);
                }
                Op::MulSub(d, a, b, c) => {
                    let product = regs.get(*a) * regs.get(*b);
                    regs.set(*d, product - regs.get(*c));
                }
                Op::UpdateCovSubMul(k, a, b) => {
                    let product = regs.get(*a) * regs.get(*b);
                    let p = &mut self.memory.p[*k as usize];
                    *p = *p - product;
                }
                Op::Call(func, d, a) => regs.set(*d, apply(*func, regs.get(*a))),
                Op::Select(sel) => {
                    let (d, t, a, b) = &**sel;
                    let pick = if self.test(t, regs) { a } else { b };
                    regs.set(*d, regs.get(*pick));
                }
                Op::StoreState(i, a) => self.memory.x[*i as usize] = regs.get(*a),
                Op::StoreCov(k, a) => self.memory.p[*k as usize] = regs.get(*a),
                Op::StoreClock(k, a) => self.memory.clock[*k as usize] = regs.get(*a),
                Op::UpdateState(o, i, a) => {
                    let x = &mut self.memory.x[*i as usize];
                    *x = binary(*o, *x, regs.get(*a));
                }
                Op::UpdateCov(o, k, a) => {
                    let p = &mut self.memory.p[*k as usize];
                    *p = binary(*o, *p, regs.get(*a));
                }
                Op::Block(inner) => {
                    if let Flow::Exit(r, v) = self.list(inner, regs, call, results) {
                        return Flow::Exit(r, v);
                    }
                }
                Op::If(branches) => {
                    let (t, then, otherwise) = &**branches;
                    let branch = if self.test(t, regs) { then } else { otherwise };
                    if let Flow::Exit(r, v) = self.list(branch, regs, call, results) {
                        return Flow::Exit(r, v);
                    }
                }
                Op::Exit(e) => return Flow::Exit(e.result, &e.values),
                Op::RowScope(scope) => {
                    if let Flow::Exit(r, values) = self.list(&scope.body, regs, call, results) {
                        results[scope.slot as usize] = outcome(r, regs);
                        for (&o, &v) in scope.outputs.iter().zip(values) {
                            regs.set(o, regs.get(v));
                        }
                    }
                }
                Op::CallRow { slot, row } => {
                    let (slot, row) = (*slot as usize, *row as usize);
                    results[slot] = if bit(&self.memory.rows, row) {
                        let y = [call.measured[slot]];
                        let inner = Call::new(&y, call.dt);
                        let f = super::model::row_function(row);
                        self.run(f, &inner, &mut [])
                            .unwrap_or(Err(Reject::Disabled))
                    } else {
                        Err(Reject::Disabled)
                    };
                }
                Op::Masked(m) => {
                    let (nos, inv) = (regs.get(m.nu_over_s), regs.get(m.inv_s));
                    self.masked(&m.u, nos, inv, regs);
                }
            }
        }
        Flow::Next
    }

    fn load(&self, src: Src, call: &Call<'_, S>) -> S {
        let m = &self.memory;
        match src {
            Src::State(i) => m.x[i as usize],
            Src::Cov(k) => m.p[k as usize],
            Src::Param(k) => m.params[k as usize],
            Src::Input(k) => m.inputs[k as usize],
            Src::Measured(k) => call.measured[k as usize],
            Src::Dt => call.dt,
            Src::Clock(k) => m.clock[k as usize],
        }
    }

    fn test(&self, t: &Test, regs: &Regs<'_, S>) -> bool {
        let r = |a: &Reg| regs.get(*a);
        match t {
            Test::NotFinite(a) => !r(a).is_finite(),
            Test::NotPositiveFinite(a) => !(r(a) > S::ZERO && r(a).is_finite()),
            Test::PositiveFinite(a) => r(a) > S::ZERO && r(a).is_finite(),
            Test::Greater(a, b) => r(a) > r(b),
            Test::Outside(y, b) => !(r(y) <= r(b) && r(y) >= -r(b)),
            Test::NotWithin(a, b) => !(r(a) >= S::ZERO && r(a) <= r(b)),
            Test::RowDisabled(row) => !bit(&self.memory.rows, *row as usize),
            Test::Inhibiting => !is_empty(&self.memory.inhibit),
            Test::Inhibited(i) => bit(&self.memory.inhibit, *i as usize),
        }
    }

    fn masked(&mut self, u: &[Reg], nu_over_s: S, inv_s: S, regs: &Regs<'_, S>) {
        let model = &self.model;
        let m = &mut self.memory;
        for (slot, &r) in m.u.iter_mut().zip(u) {
            *slot = regs.get(r);
        }
        let layout = Layout {
            row: &model.cov_row,
            col: &model.cov_col,
            row_end: model.row_end.as_deref(),
        };
        correct_masked(
            &mut m.x,
            &mut m.p,
            layout,
            &m.u,
            &mut m.k,
            nu_over_s,
            inv_s,
            &m.inhibit,
            &model.renormalize,
        );
    }
}

fn outcome<S: Scalar>(r: Result<(Reg, Reg), Reject>, regs: &Regs<'_, S>) -> RowResult<S> {
    r.map(|(nu, s)| Innovation {
        nu: regs.get(nu),
        s: regs.get(s),
    })
}

/// A function's register file. Every register an op names is below its length:
/// [`super::compile::compile`] allocates them and checks it (`Compiled::registers_valid`),
/// and the interpreter refuses a function that fails the check, so the accesses need no
/// bounds check of their own (the interpreter's inner loop).
pub(super) struct Regs<'a, S>(&'a mut [S]);

impl<'a, S: Scalar> Regs<'a, S> {
    /// # Safety
    /// Every register of the ops run with this file is below `file.len()`.
    pub(super) unsafe fn new(file: &'a mut [S]) -> Self {
        Regs(file)
    }

    #[inline(always)]
    fn get(&self, r: Reg) -> S {
        debug_assert!((r as usize) < self.0.len());
        // SAFETY: `Regs::new`'s contract: every register run is in range.
        unsafe { *self.0.get_unchecked(r as usize) }
    }

    #[inline(always)]
    fn set(&mut self, r: Reg, v: S) {
        debug_assert!((r as usize) < self.0.len());
        // SAFETY: as in `get`.
        unsafe { *self.0.get_unchecked_mut(r as usize) = v }
    }
}

fn binary<S: Scalar>(op: BinOp, a: S, b: S) -> S {
    match op {
        BinOp::Add => a + b,
        BinOp::Sub => a - b,
        BinOp::Mul => a * b,
        BinOp::Div => a / b,
    }
}

fn apply<S: Scalar>(f: Func, a: S) -> S {
    match f {
        Func::Sqrt => a.sqrt(),
        Func::Sin => a.sin(),
        Func::Cos => a.cos(),
        Func::Tan => a.tan(),
        Func::Exp => a.exp(),
        Func::Ln => a.ln(),
    }
}
