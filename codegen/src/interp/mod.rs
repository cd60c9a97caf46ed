//! The IR interpreter: any checked spec runs without generating or compiling code.
//!
//! [`Interpreter`] executes the same statements the printed module does, in the same
//! order, with the same arithmetic (`estimator_core`'s functions, constants rounded once by
//! [`Scalar::from_f64`]), so its results are bit-identical to the compiled module of the
//! same spec and precision. It implements [`estimator_core::Filter`] and does not allocate
//! once built.

mod compile;
mod exec;
mod model;

use std::sync::Arc;

use estimator_core::filter::RowResult;
use estimator_core::{Filter, Reject, Scalar, Span};

use crate::ir::FilterIr;
use crate::lower::LoweredFilter;
use compile::Compiled;
use model::Model;

pub use model::ParamField;

/// A filter run by interpreting its IR, in precision `S`.
#[derive(Clone, Debug)]
pub struct Interpreter<S: Scalar> {
    model: Arc<Model<S>>,
    memory: exec::Memory<S>,
    /// One register file per function (locals, then constants).
    registers: Vec<Vec<S>>,
}

impl<S: Scalar> Interpreter<S> {
    /// The interpreter of a lowered filter's IR, with the spec's initial state,
    /// covariance and parameters.
    pub fn new(lf: &LoweredFilter, ir: &FilterIr) -> Self {
        let model = Arc::new(Model::new(lf, ir));
        let registers = model
            .functions
            .iter()
            .map(|f: &Compiled<S>| f.registers.clone())
            .collect();
        let memory = model.initial_memory();
        Interpreter {
            model,
            memory,
            registers,
        }
    }

    /// The parameter fields, with their place in [`Self::params`].
    pub fn param_fields(&self) -> &[ParamField] {
        &self.model.params
    }

    /// Every parameter element, flat, field after field.
    pub fn params(&self) -> &[S] {
        &self.memory.params
    }
}

impl<S: Scalar> Filter for Interpreter<S> {
    type Scalar = S;

    fn name(&self) -> &str {
        &self.model.name
    }
    fn state_name(&self, i: usize) -> Option<&str> {
        self.model.state_names.get(i).map(String::as_str)
    }
    fn row_name(&self, r: usize) -> Option<&str> {
        self.model.row_names.get(r).map(String::as_str)
    }
    fn block(&self, k: usize) -> Option<Span<'_>> {
        self.model.blocks.get(k).map(model::span)
    }
    fn measurement(&self, m: usize) -> Option<Span<'_>> {
        self.model.measurements.get(m).map(model::span)
    }
    fn input(&self, k: usize) -> Option<Span<'_>> {
        self.model.inputs.get(k).map(model::span)
    }
    fn input_len(&self) -> usize {
        self.model.input_len
    }
    fn quaternion_blocks(&self) -> &[(usize, usize)] {
        &self.model.renormalize
    }
    fn state(&self) -> &[S] {
        &self.memory.x
    }
    fn state_mut(&mut self) -> &mut [S] {
        &mut self.memory.x
    }
    fn covariance(&self) -> &[S] {
        &self.memory.p
    }
    fn covariance_mut(&mut self) -> &mut [S] {
        &mut self.memory.p
    }
    fn covariance_slot(&self, i: usize, j: usize) -> Option<usize> {
        self.model.slot(i, j)
    }
    fn prediction_resets(&self) -> u32 {
        self.memory.clock[1].to_f64() as u32
    }
    fn param_name(&self, k: usize) -> Option<&str> {
        self.model.params.get(k).map(|f| f.name.as_str())
    }
    fn param(&self, name: &str) -> Option<&[S]> {
        let f = self.model.params.iter().find(|f| f.name == name)?;
        self.memory.params.get(f.offset..f.offset + f.len)
    }
    fn param_mut(&mut self, name: &str) -> Option<&mut [S]> {
        let f = self.model.params.iter().find(|f| f.name == name)?;
        self.memory.params.get_mut(f.offset..f.offset + f.len)
    }
    fn predict(&mut self, dt: S, inputs: &[S]) {
        self.memory.set_inputs(inputs);
        let ctx = exec::Call::new(&[], dt);
        self.run(model::PREDICT, &ctx, &mut []);
    }
    fn update_row(&mut self, row: usize, y: S, inputs: &[S]) -> RowResult<S> {
        if row >= self.model.row_names.len() || !estimator_core::mask::bit(&self.memory.rows, row) {
            return Err(Reject::Disabled);
        }
        self.memory.set_inputs(inputs);
        let measured = [y];
        let ctx = exec::Call::new(&measured, S::ZERO);
        self.run(model::row_function(row), &ctx, &mut [])
            .unwrap_or(Err(Reject::Disabled))
    }
    fn update_measurement(
        &mut self,
        m: usize,
        ys: &[S],
        inputs: &[S],
        out: &mut [RowResult<S>],
    ) -> bool {
        let Some(entry) = self.model.measurements.get(m) else {
            return false;
        };
        if ys.len() != entry.len || out.len() != entry.len {
            return false;
        }
        match self.model.vector_of[m] {
            Some(v) => {
                self.memory.set_inputs(inputs);
                let ctx = exec::Call::new(ys, S::ZERO);
                self.run(self.model.vector_function(v), &ctx, out);
            }
            None => out[0] = self.update_row(entry.offset, ys[0], inputs),
        }
        true
    }
    fn set_row_enabled(&mut self, row: usize, on: bool) {
        if row < self.model.row_names.len() {
            exec::set_bit(&mut self.memory.rows, row, on);
        }
    }
    fn set_inhibited(&mut self, i: usize, on: bool) {
        if i < self.memory.x.len() {
            exec::set_bit(&mut self.memory.inhibit, i, on);
        }
    }
}
