//! Jacobians by forward-mode dual numbers over the evaluator: one pass per state
//! direction, exact to rounding, independent of the symbolic derivatives of `codegen`.

use estimator_spec::eval::{EvalError, Real};
use estimator_spec::model::Estimator;
use nalgebra::{DMatrix, DVector};
use num_dual::Dual64;

/// A function value and its Jacobian with respect to the state.
#[derive(Clone, Debug, PartialEq)]
pub struct Linearization {
    pub value: DVector<f64>,
    /// `rows x state_len`: ∂value/∂x.
    pub jacobian: DMatrix<f64>,
}

fn constants(v: &[f64]) -> Vec<Dual64> {
    v.iter().map(|&a| Dual64::from_f64(a)).collect()
}

/// Evaluates `f` at `x` (f64) and, seeding one state direction at a time, its Jacobian.
fn linearize(
    x: &[f64],
    f64_eval: impl Fn(&[f64]) -> Result<Vec<f64>, EvalError>,
    dual_eval: impl Fn(&[Dual64]) -> Result<Vec<Dual64>, EvalError>,
) -> Result<Linearization, EvalError> {
    let value = DVector::from_vec(f64_eval(x)?);
    let mut jacobian = DMatrix::zeros(value.len(), x.len());
    let mut xd = constants(x);
    for j in 0..x.len() {
        xd[j] = Dual64::new(x[j], 1.0);
        let col = dual_eval(&xd)?;
        xd[j] = Dual64::from_f64(x[j]);
        if col.len() != value.len() {
            return Err(EvalError::Length {
                what: "dual result",
                expected: value.len(),
                found: col.len(),
            });
        }
        for (i, d) in col.iter().enumerate() {
            jacobian[(i, j)] = d.eps;
        }
    }
    Ok(Linearization { value, jacobian })
}

/// `f(x)` and `F = ∂f/∂x` of the process model (before any renormalisation).
pub fn process_jacobian(
    model: &Estimator,
    x: &[f64],
    params: &[f64],
    inputs: &[f64],
    dt: f64,
) -> Result<Linearization, EvalError> {
    let (pd, ud, dtd) = (constants(params), constants(inputs), Dual64::from_f64(dt));
    linearize(
        x,
        |x| model.eval_process(x, params, inputs, dt),
        |xd| model.eval_process(xd, &pd, &ud, dtd),
    )
}

/// `h(x)` and `H = ∂h/∂x` of measurement `meas`, all rows.
pub fn measurement_jacobian(
    model: &Estimator,
    meas: usize,
    x: &[f64],
    params: &[f64],
    inputs: &[f64],
) -> Result<Linearization, EvalError> {
    let (pd, ud) = (constants(params), constants(inputs));
    linearize(
        x,
        |x| model.eval_measurement(meas, x, params, inputs),
        |xd| model.eval_measurement(meas, xd, &pd, &ud),
    )
}
