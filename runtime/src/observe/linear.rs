//! The spec linearised at a point of a trajectory: the process Jacobian `F = ∂f/∂x` and
//! each measurement row's `H = ∂h/∂x`, from the symbolic model's exact sparse
//! derivatives (`codegen::elaborate`, what `estc jacobian` prints) evaluated numerically,
//! then expressed in the observability coordinates of [`super::coords`].

use codegen::elaborate::{SparseRow, SymbolicModel};
use codegen::sym::ExprId;
use estimator_spec::model::Estimator;
use nalgebra::{DMatrix, DVector};

/// The Jacobians of a spec, ready to evaluate at any state.
pub struct Linear {
    model: SymbolicModel,
    /// Environment slot of every state element, parameter element, input element, and dt.
    state_slots: Vec<usize>,
    input_slots: Vec<usize>,
    dt_slot: usize,
    /// The environment with the parameters at their defaults.
    base_env: Vec<f64>,
    f_rows: Vec<SparseRow>,
    /// Per measurement, per row.
    h_rows: Vec<Vec<SparseRow>>,
    /// Every derivative expression, for one evaluation pass.
    roots: Vec<ExprId>,
}

impl Linear {
    pub fn new(spec: &Estimator) -> Self {
        let mut model = SymbolicModel::new(spec);
        let f_rows = model.process_jacobian();
        let h_rows: Vec<Vec<SparseRow>> = (0..spec.measurements.len())
            .map(|m| model.measurement_jacobian(m))
            .collect();
        let slot = |m: &SymbolicModel, e: ExprId| m.graph.symbol_id(e).map(|s| s.index());
        let mut base_env = vec![f64::NAN; model.graph.symbol_count()];
        let defaults = spec.params.iter().flat_map(|p| p.default.iter().copied());
        for (&e, v) in model.symbols.params.iter().zip(defaults) {
            if let Some(s) = slot(&model, e) {
                base_env[s] = v;
            }
        }
        let slots = |es: &[ExprId]| -> Vec<usize> {
            es.iter()
                .map(|&e| slot(&model, e).expect("state, input and period symbols"))
                .collect()
        };
        let state_slots = slots(&model.symbols.states);
        let input_slots = slots(&model.symbols.inputs);
        let dt_slot = slots(&[model.symbols.dt])[0];
        let roots = f_rows
            .iter()
            .chain(h_rows.iter().flatten())
            .flat_map(|r| r.iter().map(|&(_, d)| d))
            .collect();
        Linear {
            model,
            state_slots,
            input_slots,
            dt_slot,
            base_env,
            f_rows,
            h_rows,
            roots,
        }
    }

    /// `f(x)`: the model's next state from `x` (inputs `u`, period `dt`).
    pub fn next(&self, x: &[f64], u: &[f64], dt: f64) -> Vec<f64> {
        let env = self.env(x, u, dt);
        self.model.graph.eval_many(&self.model.next_state, &env)
    }

    fn env(&self, x: &[f64], u: &[f64], dt: f64) -> Vec<f64> {
        let mut env = self.base_env.clone();
        for (&s, &v) in self.state_slots.iter().zip(x) {
            env[s] = v;
        }
        for (&s, &v) in self.input_slots.iter().zip(u) {
            env[s] = v;
        }
        env[self.dt_slot] = dt;
        env
    }

    /// `F` and every row's `H` (per measurement, per row) at state `x`, inputs `u` and
    /// period `dt`, dense, in the spec's state coordinates.
    pub fn at(&self, x: &[f64], u: &[f64], dt: f64) -> (DMatrix<f64>, Vec<Vec<DVector<f64>>>) {
        let env = self.env(x, u, dt);
        let values = self.model.graph.eval_many(&self.roots, &env);
        let mut values = values.into_iter();
        let n = x.len();
        let mut f = DMatrix::zeros(n, n);
        for (i, row) in self.f_rows.iter().enumerate() {
            for &(j, _) in row {
                f[(i, j)] = values.next().unwrap_or(f64::NAN);
            }
        }
        let h = self
            .h_rows
            .iter()
            .map(|rows| {
                rows.iter()
                    .map(|row| {
                        let mut h = DVector::zeros(n);
                        for &(j, _) in row {
                            h[j] = values.next().unwrap_or(f64::NAN);
                        }
                        h
                    })
                    .collect()
            })
            .collect();
        (f, h)
    }
}
