//! What an interpreter shares with its clones: names, layouts, parameter fields, initial
//! values and the compiled functions of one filter.

use std::collections::HashMap;

use estimator_core::{Scalar, Span};
use estimator_spec::model::Estimator;

use super::compile::{compile, Compiled};
use super::exec::Memory;
use crate::ir::{FilterIr, ParamRef};
use crate::lower::LoweredFilter;

/// The function index of `predict`; rows follow, then the vector updates.
pub(super) const PREDICT: usize = 0;

pub(super) fn row_function(row: usize) -> usize {
    1 + row
}

/// A runtime parameter field: its name and its elements in the flat parameter vector.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParamField {
    pub name: String,
    pub offset: usize,
    pub len: usize,
}

/// A named range (a state block, a measurement's rows, an input).
#[derive(Clone, Debug)]
pub(super) struct NamedRange {
    pub name: String,
    pub offset: usize,
    pub len: usize,
}

pub(super) fn span(r: &NamedRange) -> Span<'_> {
    Span {
        name: &r.name,
        offset: r.offset,
        len: r.len,
    }
}

#[derive(Debug)]
pub(super) struct Model<S> {
    pub name: String,
    pub state_names: Vec<String>,
    pub row_names: Vec<String>,
    pub blocks: Vec<NamedRange>,
    pub measurements: Vec<NamedRange>,
    /// Per measurement, its vector update (an index among the vector functions).
    pub vector_of: Vec<Option<usize>>,
    pub inputs: Vec<NamedRange>,
    pub input_len: usize,
    pub params: Vec<ParamField>,
    pub functions: Vec<Compiled<S>>,
    pub cov_row: Vec<usize>,
    pub cov_col: Vec<usize>,
    pub row_end: Option<Vec<usize>>,
    pub renormalize: Vec<(usize, usize)>,
    slots: Vec<Option<usize>>,
    initial: Memory<S>,
}

impl<S: Scalar> Model<S> {
    pub(super) fn new(lf: &LoweredFilter, ir: &FilterIr) -> Self {
        let spec = &lf.spec;
        let (params, values, index) = param_table::<S>(lf);
        let param_index = |r: ParamRef| index.get(&r).copied().unwrap_or(0) as u32;
        let functions = ir.functions().map(|f| compile(f, &param_index)).collect();
        let ranges = |items: Vec<(String, usize, usize)>| -> Vec<NamedRange> {
            items
                .into_iter()
                .map(|(name, offset, len)| NamedRange { name, offset, len })
                .collect()
        };
        let input_offsets = spec.input_offsets();
        let n = spec.state_len();
        let mut initial = Memory::new(
            n,
            lf.covariance.stored(),
            values,
            spec.input_len(),
            lf.rows.len(),
        );
        initial.x = spec.initial_state().into_iter().map(S::from_f64).collect();
        let var = spec.initial_variance();
        for (k, &(i, j)) in lf.covariance.entries.iter().enumerate() {
            initial.p[k] = if i == j { S::from_f64(var[i]) } else { S::ZERO };
        }
        Model {
            name: spec.name.clone(),
            state_names: spec.state_element_names(),
            row_names: lf.rows.iter().map(|r| r.name.clone()).collect(),
            blocks: ranges(
                spec.states
                    .iter()
                    .map(|s| (s.name.clone(), s.offset, s.len()))
                    .collect(),
            ),
            measurements: ranges(
                ir.measurements
                    .iter()
                    .map(|m| (m.name.clone(), m.first_row, m.rows))
                    .collect(),
            ),
            vector_of: ir.measurements.iter().map(|m| m.vector).collect(),
            inputs: ranges(
                spec.inputs
                    .iter()
                    .zip(&input_offsets)
                    .map(|(u, &o)| (u.name.clone(), o, u.ty.len()))
                    .collect(),
            ),
            input_len: spec.input_len(),
            params,
            functions,
            cov_row: lf.covariance.entries.iter().map(|&(i, _)| i).collect(),
            cov_col: lf.covariance.entries.iter().map(|&(_, j)| j).collect(),
            row_end: ir.row_end.clone(),
            renormalize: ir.renormalize.clone(),
            slots: slot_table(lf),
            initial,
        }
    }

    pub(super) fn initial_memory(&self) -> Memory<S> {
        self.initial.clone()
    }

    pub(super) fn vector_function(&self, v: usize) -> usize {
        1 + self.row_names.len() + v
    }

    pub(super) fn slot(&self, i: usize, j: usize) -> Option<usize> {
        let n = self.state_names.len();
        let (i, j) = (i.min(j), i.max(j));
        if j >= n {
            return None;
        }
        self.slots[i * n + j]
    }
}

/// The stored slot of each `(i, j)`, `i ≤ j`, at `i·n + j` (a dense table: a run reads
/// every variance at every tick).
fn slot_table(lf: &LoweredFilter) -> Vec<Option<usize>> {
    let n = lf.spec.state_len();
    let mut slots = vec![None; n * n];
    for (k, &(i, j)) in lf.covariance.entries.iter().enumerate() {
        slots[i.min(j) * n + i.max(j)] = Some(k);
    }
    slots
}

/// The parameter fields in the generated `Params::FIELDS` order — spec parameters (not
/// fixed), `q_<block>`, then `r_<measurement>`, `gate_<measurement>` and
/// `bound_<measurement>` — their default
/// values, and where each IR parameter element lives.
fn param_table<S: Scalar>(
    lf: &LoweredFilter,
) -> (Vec<ParamField>, Vec<S>, HashMap<ParamRef, usize>) {
    let spec: &Estimator = &lf.spec;
    let mut fields = Vec::new();
    let mut values: Vec<S> = Vec::new();
    let mut index = HashMap::new();
    let mut field = |name: String, defaults: &[f64], refs: Vec<ParamRef>| {
        let offset = values.len();
        for (k, r) in refs.into_iter().enumerate() {
            index.insert(r, offset + k);
        }
        values.extend(defaults.iter().map(|&v| S::from_f64(v)));
        fields.push(ParamField {
            name,
            offset,
            len: defaults.len(),
        });
    };
    for (param, p) in spec.params.iter().enumerate() {
        if !lf.is_fixed(param) {
            let refs = (0..p.ty.len())
                .map(|element| ParamRef::Model { param, element })
                .collect();
            field(p.name.clone(), &p.default, refs);
        }
    }
    for s in &spec.states {
        if let Some(noise) = &s.noise {
            let refs = (0..s.len())
                .map(|i| ParamRef::Noise {
                    state: s.offset + i,
                })
                .collect();
            field(format!("q_{}", s.name), &noise.values, refs);
        }
    }
    for (measurement, m) in spec.measurements.iter().enumerate() {
        let refs = (0..m.ty.len())
            .map(|row| ParamRef::Variance { measurement, row })
            .collect();
        field(format!("r_{}", m.name), &m.variance, refs);
        let gate = [m.gate.unwrap_or(f64::INFINITY)];
        field(
            format!("gate_{}", m.name),
            &gate,
            vec![ParamRef::Gate { measurement }],
        );
        let bound = [m.bound.unwrap_or(f64::INFINITY)];
        field(
            format!("bound_{}", m.name),
            &bound,
            vec![ParamRef::Bound { measurement }],
        );
    }
    for (bound, s, defaults) in crate::lower::program::safeguard_fields(spec) {
        let refs = (0..s.len()).map(|i| bound.param(s.offset + i)).collect();
        field(format!("{}_{}", bound.key(), s.name), defaults, refs);
    }
    if let Some(limit) = spec.process.prediction_limit {
        let refs = vec![ParamRef::PredictionLimit];
        field("prediction_limit".to_owned(), &[limit], refs);
    }
    (fields, values, index)
}
