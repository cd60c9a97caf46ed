//! Lowering: a checked spec, elaborated onto the DAG, becomes the filter's programs — the
//! covariance structure, one `predict` and one update per scalar measurement row — as
//! ordered steps of CSE'd straight-line code plus the structured rank-one correction;
//! [`program`] then turns them into the [`crate::ir::FilterIr`] that printers, the op-count
//! pass and the interpreter read.

pub(crate) mod error_state;
mod predict;
pub mod program;
mod quaternion_basis;
pub mod structure;
mod update;

use estimator_spec::model::Estimator;

use crate::elaborate::{SparseRow, SymbolicModel};
use crate::sym::{ExprId, OpCount, Program, SymbolId};

pub use program::RankOneStyle;

pub use structure::CovarianceStructure;

/// Where a step's output goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// A named local, a symbol that later steps read.
    Local(SymbolId),
    /// The new value of state element `i`.
    State(usize),
    /// The new value of packed covariance slot `k`.
    Cov(usize),
}

/// One block of straight-line code: a CSE'd program whose outputs are bound to targets.
#[derive(Clone, Debug)]
pub struct Step {
    /// What the step computes, for comments (`"F entries"`, `"u = P Hᵀ"`).
    pub label: &'static str,
    pub program: Program,
    pub targets: Vec<Target>,
    /// The covariance symbols this step reads stand for the stored entries as they are when
    /// the step starts (earlier steps may have rewritten them in place), not as they were
    /// when the function started.
    pub load_cov: bool,
}

/// A quaternion block renormalised after predict and update.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Renormalize {
    /// Offset of the block's first element.
    pub offset: usize,
    pub len: usize,
}

/// The prediction `x ← f(x)`, `P ← F P Fᵀ + Qd`.
#[derive(Clone, Debug)]
pub struct PredictFn {
    pub steps: Vec<Step>,
    /// State elements whose value changes (the others keep theirs).
    pub moved_states: Vec<usize>,
    pub renormalize: Vec<Renormalize>,
}

/// One scalar measurement row's update.
#[derive(Clone, Debug)]
pub struct RowFn {
    /// `gyro_x`, `gps_pos_0`, `baro` (measurement name, `_`, row name).
    pub name: String,
    pub measurement: usize,
    pub row: usize,
    /// Global row index over all measurements.
    pub index: usize,
    /// Steps computing `h`, the non-constant H entries, `u = P Hᵀ` and `s = H u + r`.
    pub steps: Vec<Step>,
    /// The local holding `h(x)`.
    pub h: SymbolId,
    /// The local holding the innovation variance `s` (the noise variance included).
    pub s: SymbolId,
    /// `(state, local)`: the non-zero entries of `u = P Hᵀ`.
    pub u: Vec<(usize, SymbolId)>,
    /// `(slot, a, b)`: packed slot of P and the positions in `u` of its row and column,
    /// for every stored entry the rank-one correction touches.
    pub rank_one: Vec<(usize, usize, usize)>,
    /// Columns of the state where this row's H is non-zero.
    pub h_support: Vec<usize>,
    /// `(column, value)`: this row's H entries, each a constant, a model symbol or the
    /// local that the first step computes.
    pub h_entries: Vec<(usize, ExprId)>,
    pub renormalize: Vec<Renormalize>,
    /// The error-state quaternions this row corrects (see `lower::error_state`).
    pub error_state: Vec<ErrorCorrection>,
}

/// How a row corrects one error-state quaternion: its `δθ = u·(ν/s)` on the block's vector
/// indices, applied as `q ← q ⊗ (1, δθ/2)`, then `reset` (`P ← G P Gᵀ`) with `δθ/2` bound
/// to `half_theta`.
#[derive(Clone, Debug)]
pub struct ErrorCorrection {
    /// Offset of the quaternion block (`δθ` at `offset + 1 .. offset + 4`).
    pub offset: usize,
    pub half_theta: [SymbolId; 3],
    pub reset: Step,
}

/// The vector update of one measurement with several rows (`update_gyro`).
#[derive(Clone, Debug)]
pub struct VectorFn {
    pub measurement: usize,
    /// Indices into [`LoweredFilter::rows`], in order.
    pub rows: Vec<usize>,
    /// Whether the rows are fused: each row's gain is computed against the covariance
    /// less the earlier rows' pending corrections (`P⁽ʳ⁾ Hᵣᵀ = P Hᵣᵀ − Σₚ uₚ (kₚ·Hᵣ)`), the
    /// state is corrected row by row, and P is corrected once, by the sum of the accepted
    /// rows' rank-one terms, in one pass over the stored triangle. Possible when every row
    /// has the same `u` support (then the same rank-one entries).
    pub fused: bool,
}

/// Everything the emitters need for one spec.
pub struct LoweredFilter {
    pub spec: Estimator,
    pub model: SymbolicModel,
    pub covariance: CovarianceStructure,
    /// The symbols of the packed covariance slots, in slot order.
    pub cov_symbols: Vec<ExprId>,
    /// Per measurement, the symbols of the runtime noise variances (one per row).
    pub variance_params: Vec<Vec<ExprId>>,
    /// Per state element, the runtime process-noise symbol (None: no noise).
    pub noise_params: Vec<Option<ExprId>>,
    /// Symbols with an index below this are module-wide (model, covariance, noises); the
    /// others are locals of one generated function.
    pub global_symbols: usize,
    /// Parameters (indices into `spec.params`) fixed at generation time.
    pub fixed_params: Vec<usize>,
    pub predict: PredictFn,
    pub rows: Vec<RowFn>,
    /// One per measurement with two rows or more.
    pub vectors: Vec<VectorFn>,
    /// Offsets of the error-state quaternion blocks (their `q_0` index has no covariance).
    pub error_blocks: Vec<usize>,
}

/// How `predict` computes `F P Fᵀ` (see [`predict`](self) for the strategies).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PredictStrategy {
    /// Every strategy built, the one with the fewest ops kept.
    #[default]
    Cheapest,
    /// F factored into elementary row-group factors applied to P in place.
    Chained,
    /// `M = F P` where needed, then `M Fᵀ` on the stored triangle.
    Staged,
    /// Every new entry `Σ F_ik P_kl F_jl` expanded and CSE'd at once.
    Expanded,
}

/// Options of the lowering.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LowerOptions {
    /// Parameters fixed at their defaults at generation time (by name): they leave the
    /// runtime `Params` and fold into the code.
    pub fixed_params: Vec<String>,
    /// How `predict` is computed.
    pub predict: PredictStrategy,
}

impl LoweredFilter {
    /// Lowers a checked spec with every parameter a runtime value.
    pub fn new(spec: &Estimator) -> Self {
        // The cheapest strategy always exists (staged and expanded always apply).
        Self::lower_with(spec, Vec::new(), PredictStrategy::Cheapest)
            .unwrap_or_else(|e| unreachable!("{e}"))
    }

    /// Lowers a checked spec with options; an unknown parameter name is an error.
    pub fn with_options(spec: &Estimator, opts: &LowerOptions) -> Result<Self, String> {
        let mut fixed = Vec::new();
        for name in &opts.fixed_params {
            match spec.params.iter().position(|p| &p.name == name) {
                Some(k) => fixed.push(k),
                None => {
                    let known: Vec<&str> = spec.params.iter().map(|p| p.name.as_str()).collect();
                    return Err(format!(
                        "`{name}` is not a parameter of `{}` (parameters: {})",
                        spec.name,
                        known.join(", ")
                    ));
                }
            }
        }
        fixed.sort_unstable();
        fixed.dedup();
        Self::lower_with(spec, fixed, opts.predict)
    }

    /// Whether parameter `k` is fixed at generation time.
    pub fn is_fixed(&self, k: usize) -> bool {
        self.fixed_params.contains(&k)
    }

    fn lower_with(
        spec: &Estimator,
        fixed_params: Vec<usize>,
        strategy: PredictStrategy,
    ) -> Result<Self, String> {
        let mut model = SymbolicModel::with_fixed(spec, &fixed_params);
        let error_blocks = error_state::blocks(spec);
        let (f_rows, h_rows) = jacobians(&mut model, spec, &error_blocks);
        let support = |row: &SparseRow| row.iter().map(|&(c, _)| c).collect::<Vec<_>>();
        let f_support: Vec<Vec<usize>> = f_rows.iter().map(support).collect();
        let h_support: Vec<Vec<usize>> = h_rows.iter().flatten().map(support).collect();
        let n = spec.state_len();
        let reset = error_state::reset_support(n, &error_blocks);
        let covariance =
            CovarianceStructure::analyse_with(n, &[&f_support, &reset], &h_support, &error_blocks);
        let cov_symbols = covariance
            .entries
            .iter()
            .map(|&(i, j)| model.graph.symbol(&format!("P{i}_{j}")))
            .collect();

        let mut noise_params = vec![None; n];
        for block in &spec.states {
            if block.noise.is_some() {
                for i in 0..block.len() {
                    let name = format!("q_{}", block.element_name(i));
                    noise_params[block.offset + i] = Some(model.graph.symbol(&name));
                }
            }
        }
        let variance_params = spec
            .measurements
            .iter()
            .map(|m| {
                m.rows
                    .iter()
                    .map(|r| {
                        let name = if r.is_empty() {
                            format!("r_{}", m.name)
                        } else {
                            format!("r_{}_{}", m.name, r)
                        };
                        model.graph.symbol(&name)
                    })
                    .collect()
            })
            .collect();
        let renormalize: Vec<Renormalize> = spec
            .states
            .iter()
            .filter(|s| s.renormalize)
            .map(|s| Renormalize {
                offset: s.offset,
                len: s.len(),
            })
            .collect();

        let global_symbols = model.graph.symbol_count();
        let mut lowered = LoweredFilter {
            spec: spec.clone(),
            model,
            covariance,
            cov_symbols,
            variance_params,
            noise_params,
            global_symbols,
            fixed_params,
            predict: PredictFn {
                steps: Vec::new(),
                moved_states: Vec::new(),
                renormalize: renormalize.clone(),
            },
            rows: Vec::new(),
            vectors: Vec::new(),
            error_blocks,
        };
        lowered.predict = predict::lower(&mut lowered, &f_rows, renormalize.clone(), strategy)
            .ok_or_else(|| {
                format!(
                    "the {strategy:?} predict does not apply to `{}`: an intermediate factor \
                     would leave the stored covariance pattern",
                    spec.name
                )
            })?;
        let mut index = 0;
        for (m, rows) in h_rows.iter().enumerate() {
            for (r, h_row) in rows.iter().enumerate() {
                let row = update::lower(&mut lowered, m, r, index, h_row, renormalize.clone());
                lowered.rows.push(row);
                index += 1;
            }
        }
        lowered.vectors = (0..spec.measurements.len())
            .filter_map(|m| {
                let rows: Vec<usize> = (0..lowered.rows.len())
                    .filter(|&k| lowered.rows[k].measurement == m)
                    .collect();
                if rows.len() < 2 {
                    return None;
                }
                let support = |k: usize| lowered.rows[k].u.iter().map(|&(a, _)| a);
                let fused = rows.iter().all(|&k| support(k).eq(support(rows[0])));
                Some(VectorFn {
                    measurement: m,
                    rows,
                    fused,
                })
            })
            .collect();
        Ok(lowered)
    }

    /// The covariance entry (i, j) as an expression: its slot's symbol, or zero.
    pub(crate) fn cov(&mut self, i: usize, j: usize) -> ExprId {
        match self.covariance.slot(i, j) {
            Some(k) => self.cov_symbols[k],
            None => self.model.graph.zero(),
        }
    }
}

impl LoweredFilter {
    /// A block of states as text: whole state blocks by name, partial ones by element
    /// (`{r, v, a}`, `{q, w_0}`).
    pub fn block_label(&self, block: &[usize]) -> String {
        let mut labels = Vec::new();
        for s in &self.spec.states {
            let inside: Vec<usize> = (s.offset..s.offset + s.len())
                .filter(|i| block.contains(i))
                .collect();
            if inside.len() == s.len() {
                labels.push(s.name.clone());
            } else {
                labels.extend(inside.iter().map(|&i| s.element_name(i - s.offset)));
            }
        }
        format!("{{{}}}", labels.join(", "))
    }

    /// The number of rows of measurement `m`.
    pub fn measurement_rows(&self, m: usize) -> usize {
        self.rows.iter().filter(|r| r.measurement == m).count()
    }

    /// Whether a row's steps read an input.
    pub fn row_reads_inputs(&self, row: &RowFn) -> bool {
        let used = program::used_symbols(&row.steps);
        self.model.symbols.inputs.iter().any(|&e| {
            self.model
                .graph
                .symbol_id(e)
                .is_some_and(|s| used.contains(&s))
        })
    }

    /// Ops of the Kalman gain alone, `K = P Hᵀ / (H P Hᵀ + r)` given H: `u = P Hᵀ`,
    /// `s = H u + r`, one division `1/s`, then one product per non-zero entry of `u` —
    /// the figure the report quotes (§2.5.2.1: 12 products, 14 additions, one division for
    /// the gyro `p` row of the orientation sub-filter).
    pub fn row_gain_ops(&self, row: &RowFn) -> OpCount {
        let mut ops = steps_ops(row.steps.get(1..).unwrap_or(&[]));
        ops.div += 1;
        ops.mul += row.u.len();
        ops
    }

    /// Ops of evaluating `h(x)` and the non-constant entries of H for one row (the first step).
    pub fn row_h_ops(&self, row: &RowFn) -> OpCount {
        row.steps
            .first()
            .map(|s| s.program.op_count())
            .unwrap_or_default()
    }
}

/// F and every H, on the tangent space of the error-state quaternions when there are any.
fn jacobians(
    model: &mut SymbolicModel,
    spec: &Estimator,
    blocks: &[usize],
) -> (Vec<SparseRow>, Vec<Vec<SparseRow>>) {
    let f_rows = model.process_jacobian();
    let h_rows: Vec<Vec<SparseRow>> = (0..spec.measurements.len())
        .map(|m| model.measurement_jacobian(m))
        .collect();
    if blocks.is_empty() {
        return (f_rows, h_rows);
    }
    let states = model.symbols.states.clone();
    let next = model.next_state.clone();
    let ids = model.state_symbol_ids();
    let g = &mut model.graph;
    let f_rows = error_state::process_rows(g, &states, &next, &ids, &f_rows, blocks);
    let h_rows = h_rows
        .iter()
        .map(|rows| error_state::measurement_rows(g, &states, rows, blocks))
        .collect();
    (f_rows, h_rows)
}

fn steps_ops(steps: &[Step]) -> OpCount {
    let mut total = OpCount::default();
    for s in steps {
        total += s.program.op_count();
    }
    total
}
