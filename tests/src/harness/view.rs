//! Any [`Filter`] — a generated module's `Filter` or the IR interpreter — seen through `f64`
//! values, so that the equivalence tests are written once, generically, and compare with
//! the reference in `f64`. Each function converts to and from the filter's `Scalar` and
//! refuses (with an error, never silently) a slice of the wrong length or an unknown
//! index or name, where the trait itself would ignore it.

use estimator_core::filter::RowResult;
use estimator_core::{Filter, Reject, Scalar};
use estimator_spec::model::Estimator;

/// One row's result in `f64`: the innovation `(ν, s)`, or why the row was rejected.
pub type Verdict = Result<(f64, f64), Reject>;

/// `v` rounded to `S` (the identity for f64).
pub fn round<S: Scalar>(v: f64) -> f64 {
    S::from_f64(v).to_f64()
}

/// The unit roundoff of `S` (2⁻⁵³ for f64, 2⁻²⁴ for f32): the largest power of two `u`
/// for which `1 + u` rounds to 1 in `S`.
pub fn unit_roundoff<S: Scalar>() -> f64 {
    let mut u = 1.0;
    while round::<S>(1.0 + u) != 1.0 {
        u /= 2.0;
    }
    u
}

/// The precision's name of a filter (`"f64"` or `"f32"`).
pub fn precision<F: Filter + ?Sized>(_: &F) -> &'static str {
    <F::Scalar as Scalar>::NAME
}

fn to_f64<S: Scalar>(v: &[S]) -> Vec<f64> {
    v.iter().map(|a| a.to_f64()).collect()
}

fn from_f64<S: Scalar>(v: &[f64]) -> Vec<S> {
    v.iter().map(|&a| S::from_f64(a)).collect()
}

/// Copies `values` into `slots`, rounded to `S`, if the lengths agree.
fn store<S: Scalar>(slots: &mut [S], values: &[f64], what: &str) -> Result<(), String> {
    if slots.len() != values.len() {
        return Err(format!(
            "{what}: {} values expected, got {}",
            slots.len(),
            values.len()
        ));
    }
    for (slot, &v) in slots.iter_mut().zip(values) {
        *slot = S::from_f64(v);
    }
    Ok(())
}

/// The flat inputs rounded to `S`, if there are exactly as many as the filter takes.
fn inputs<F: Filter + ?Sized>(f: &F, u: &[f64]) -> Result<Vec<F::Scalar>, String> {
    if u.len() != f.input_len() {
        return Err(format!(
            "{} inputs expected, got {}",
            f.input_len(),
            u.len()
        ));
    }
    Ok(from_f64(u))
}

/// The state vector.
pub fn x_f64<F: Filter + ?Sized>(f: &F) -> Vec<f64> {
    to_f64(f.state())
}

/// Sets the state vector (every element).
pub fn set_x<F: Filter + ?Sized>(f: &mut F, x: &[f64]) -> Result<(), String> {
    store(f.state_mut(), x, "state")
}

/// The packed covariance, slot by slot.
pub fn p_f64<F: Filter + ?Sized>(f: &F) -> Vec<f64> {
    to_f64(f.covariance())
}

/// Sets the packed covariance (every slot).
pub fn set_p<F: Filter + ?Sized>(f: &mut F, p: &[f64]) -> Result<(), String> {
    store(f.covariance_mut(), p, "covariance")
}

/// A parameter field by name (`g0`, `q_<block>`, `r_<measurement>`, `gate_<measurement>`).
pub fn param_f64<F: Filter + ?Sized>(f: &F, name: &str) -> Result<Vec<f64>, String> {
    f.param(name)
        .map(to_f64)
        .ok_or_else(|| format!("no parameter field `{name}`"))
}

/// Sets a parameter field by name (every element).
pub fn set_param<F: Filter + ?Sized>(f: &mut F, name: &str, values: &[f64]) -> Result<(), String> {
    let slots = f
        .param_mut(name)
        .ok_or_else(|| format!("no parameter field `{name}`"))?;
    store(slots, values, name)
}

/// The spec's parameters flattened in declaration order (row-major), read by name.
pub fn model_params<F: Filter + ?Sized>(f: &F, model: &Estimator) -> Result<Vec<f64>, String> {
    let mut flat = Vec::with_capacity(model.param_len());
    for p in &model.params {
        flat.extend(param_f64(f, &p.name)?);
    }
    Ok(flat)
}

/// Sets the spec's parameters from their flat form (see [`model_params`]), by name.
pub fn set_model_params<F: Filter + ?Sized>(
    f: &mut F,
    model: &Estimator,
    flat: &[f64],
) -> Result<(), String> {
    if flat.len() != model.param_len() {
        return Err(format!(
            "{} parameter values expected, got {}",
            model.param_len(),
            flat.len()
        ));
    }
    for (p, offset) in model.params.iter().zip(model.param_offsets()) {
        set_param(f, &p.name, &flat[offset..offset + p.ty.len()])?;
    }
    Ok(())
}

/// Freezes exactly the states `frozen` (every other state released).
pub fn set_inhibited_states<F: Filter + ?Sized>(f: &mut F, frozen: &[usize]) {
    for i in 0..f.state().len() {
        f.set_inhibited(i, frozen.contains(&i));
    }
}

/// Switches row `row` on or off.
pub fn set_row<F: Filter + ?Sized>(f: &mut F, row: usize, on: bool) -> Result<(), String> {
    if row >= f.row_count() {
        return Err(format!("no row {row}"));
    }
    f.set_row_enabled(row, on);
    Ok(())
}

/// Per measurement, its first row and number of rows.
pub fn measurement_rows<F: Filter + ?Sized>(f: &F) -> Vec<(usize, usize)> {
    (0..f.measurement_count())
        .filter_map(|m| f.measurement(m))
        .map(|s| (s.offset, s.len))
        .collect()
}

/// `predict(dt, inputs)`.
pub fn predict<F: Filter + ?Sized>(f: &mut F, dt: f64, u: &[f64]) -> Result<(), String> {
    let u = inputs(f, u)?;
    f.predict(<F::Scalar as Scalar>::from_f64(dt), &u);
    Ok(())
}

fn verdict<S: Scalar>(r: RowResult<S>) -> Verdict {
    r.map(|i| (i.nu.to_f64(), i.s.to_f64()))
}

/// `update_row(row, y, inputs)`: `(ν, s)` or the rejection.
pub fn update_row<F: Filter + ?Sized>(
    f: &mut F,
    row: usize,
    y: f64,
    u: &[f64],
) -> Result<Verdict, String> {
    if row >= f.row_count() {
        return Err(format!("no row {row}"));
    }
    let u = inputs(f, u)?;
    Ok(verdict(f.update_row(
        row,
        <F::Scalar as Scalar>::from_f64(y),
        &u,
    )))
}

/// `update_measurement(m, y, inputs, ..)`: every row of measurement `m` through its vector
/// update; one verdict per row.
pub fn update_measurement<F: Filter + ?Sized>(
    f: &mut F,
    m: usize,
    y: &[f64],
    u: &[f64],
) -> Result<Vec<Verdict>, String> {
    let u = inputs(f, u)?;
    let y: Vec<F::Scalar> = from_f64(y);
    let mut out = vec![Err(Reject::Disabled); y.len()];
    if !f.update_measurement(m, &y, &u, &mut out) {
        return Err(format!("measurement {m} with {} values refused", y.len()));
    }
    Ok(out.into_iter().map(verdict).collect())
}

/// The reference's verdict in the filters' terms (`None` for the reference's errors that a
/// filter cannot return: dimension and evaluation errors).
pub fn reject_of_reference(r: &crate::Reject) -> Option<Reject> {
    match r {
        crate::Reject::NotFinite => Some(Reject::NonFiniteMeasurement),
        crate::Reject::BadInnovationVariance => Some(Reject::NonPositiveVariance),
        crate::Reject::Gated { .. } => Some(Reject::Gate),
        crate::Reject::NegativeVariance => Some(Reject::NegativeVariance),
        crate::Reject::Dimension(_) | crate::Reject::Eval(_) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_roundoff_is_half_the_machine_epsilon() {
        assert_eq!(unit_roundoff::<f64>(), f64::EPSILON / 2.0);
        assert_eq!(unit_roundoff::<f32>(), f64::from(f32::EPSILON) / 2.0);
    }

    #[test]
    fn round_is_the_cast() {
        assert_eq!(round::<f64>(0.1), 0.1);
        assert_eq!(round::<f32>(0.1), f64::from(0.1f32));
    }
}
