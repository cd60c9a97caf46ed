//! [`GeneratedFilter`]: one generated module seen through `f64` slices, so that the
//! equivalence tests are written once, generically, and instantiated for every spec and
//! precision by [`generated_adapter!`](crate::generated_adapter).

/// Why the generated code rejected a row (its `Reject`, precision-independent).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rejection {
    NonFiniteMeasurement,
    NonPositiveVariance,
    Gate,
    Disabled,
}

impl Rejection {
    /// The reference's verdict in the generated code's terms (`None` for the reference's
    /// errors that the generated code cannot return: dimension and evaluation errors).
    pub fn of_reference(r: &crate::Reject) -> Option<Rejection> {
        match r {
            crate::Reject::NotFinite => Some(Rejection::NonFiniteMeasurement),
            crate::Reject::BadInnovationVariance => Some(Rejection::NonPositiveVariance),
            crate::Reject::Gated { .. } => Some(Rejection::Gate),
            crate::Reject::Dimension(_) | crate::Reject::Eval(_) => None,
        }
    }
}

/// A generated filter module, through `f64` values (converted to and from its `Scalar`).
pub trait GeneratedFilter: Clone {
    /// `"f64"` or `"f32"`.
    const PRECISION: &'static str;
    /// The unit roundoff of `Scalar`.
    const EPSILON: f64;

    /// The spec's name (`NAME`).
    fn name() -> &'static str;
    /// `Filter::new()`.
    fn new() -> Self;
    /// `COV_ROW`, `COV_COL`.
    fn cov_layout() -> (&'static [usize], &'static [usize]);
    /// `ROW_NAMES`.
    fn row_names() -> &'static [&'static str];
    fn n_states() -> usize;
    fn n_params() -> usize;
    fn n_inputs() -> usize;
    /// Rounds `v` to `Scalar` (identity for f64).
    fn round(v: f64) -> f64;

    fn x(&self) -> Vec<f64>;
    fn set_x(&mut self, x: &[f64]) -> Result<(), String>;
    /// The packed covariance, slot by slot.
    fn p(&self) -> Vec<f64>;
    fn set_p(&mut self, p: &[f64]) -> Result<(), String>;
    /// `Params::model()`.
    fn model_params(&self) -> Vec<f64>;
    /// `Params::set_model`.
    fn set_model_params(&mut self, v: &[f64]) -> Result<(), String>;
    /// A `Params` field by name (`q_<block>`, `r_<measurement>`, `gate_<measurement>`, …).
    fn param_field(&self, field: &str) -> Result<Vec<f64>, String>;
    fn set_param_field(&mut self, field: &str, values: &[f64]) -> Result<(), String>;

    /// `Filter::inhibit`: exactly these states frozen.
    fn set_inhibit(&mut self, frozen: &[usize]);
    /// Switches row `row` (an index into `Row::ALL`) on or off in `Filter::rows`.
    fn set_row_enabled(&mut self, row: usize, enabled: bool) -> Result<(), String>;

    /// `predict(dt, &Inputs::from_flat(inputs))`.
    fn predict(&mut self, dt: f64, inputs: &[f64]) -> Result<(), String>;
    /// `update_row(Row::ALL[row], y, &Inputs::from_flat(inputs))`: `(ν, s)` or the rejection.
    fn update(
        &mut self,
        row: usize,
        y: f64,
        inputs: &[f64],
    ) -> Result<Result<(f64, f64), Rejection>, String>;
    /// `MEASUREMENT_ROWS`: per measurement, its first row and number of rows.
    fn measurement_rows() -> &'static [(usize, usize)];
    /// `update_measurement(m, y, &Inputs::from_flat(inputs), ..)`: every row of
    /// measurement `m` through its vector update; one result per row.
    #[allow(clippy::type_complexity)]
    fn update_measurement(
        &mut self,
        m: usize,
        y: &[f64],
        inputs: &[f64],
    ) -> Result<Vec<Result<(f64, f64), Rejection>>, String>;
}

/// Copies `v` into a `[S; N]`, rounding each element with `as`.
#[macro_export]
#[doc(hidden)]
macro_rules! __to_array {
    ($v:expr, $n:expr, $s:ty) => {{
        let v: &[f64] = $v;
        if v.len() != $n {
            Err(format!("expected {} values, got {}", $n, v.len()))
        } else {
            let mut a: [$s; $n] = [0.0; $n];
            for (slot, value) in a.iter_mut().zip(v) {
                *slot = *value as $s;
            }
            Ok(a)
        }
    }};
}

/// `generated_adapter!(name)` defines `mod name { pub struct F64(..); pub struct F32(..); }`
/// wrapping `generated::f64::name::Filter` and `generated::f32::name::Filter`, both
/// implementing [`GeneratedFilter`]. Use it from a test crate that depends on `generated`.
#[macro_export]
macro_rules! generated_adapter {
    ($name:ident) => {
        pub mod $name {
            $crate::generated_adapter!(@one F64, f64, $name);
            $crate::generated_adapter!(@one F32, f32, $name);
        }
    };
    (@one $wrapper:ident, $prec:ident, $name:ident) => {
        #[derive(Clone, Debug)]
        pub struct $wrapper(pub ::generated::$prec::$name::Filter);

        impl $crate::harness::GeneratedFilter for $wrapper {
            const PRECISION: &'static str = stringify!($prec);
            const EPSILON: f64 = $prec::EPSILON as f64 / 2.0;

            fn name() -> &'static str {
                ::generated::$prec::$name::NAME
            }
            fn new() -> Self {
                $wrapper(::generated::$prec::$name::Filter::new())
            }
            fn cov_layout() -> (&'static [usize], &'static [usize]) {
                (
                    &::generated::$prec::$name::COV_ROW,
                    &::generated::$prec::$name::COV_COL,
                )
            }
            fn row_names() -> &'static [&'static str] {
                &::generated::$prec::$name::ROW_NAMES
            }
            fn n_states() -> usize {
                ::generated::$prec::$name::N_STATES
            }
            fn n_params() -> usize {
                ::generated::$prec::$name::N_PARAMS
            }
            fn n_inputs() -> usize {
                ::generated::$prec::$name::N_INPUTS
            }
            fn round(v: f64) -> f64 {
                v as $prec as f64
            }
            fn x(&self) -> Vec<f64> {
                self.0.state.x.iter().map(|&v| v as f64).collect()
            }
            fn set_x(&mut self, x: &[f64]) -> Result<(), String> {
                self.0.state.x =
                    $crate::__to_array!(x, ::generated::$prec::$name::N_STATES, $prec)?;
                Ok(())
            }
            fn p(&self) -> Vec<f64> {
                self.0.cov.p.iter().map(|&v| v as f64).collect()
            }
            fn set_p(&mut self, p: &[f64]) -> Result<(), String> {
                self.0.cov.p = $crate::__to_array!(p, ::generated::$prec::$name::N_COV, $prec)?;
                Ok(())
            }
            fn model_params(&self) -> Vec<f64> {
                self.0.params.model().iter().map(|&v| v as f64).collect()
            }
            fn set_model_params(&mut self, v: &[f64]) -> Result<(), String> {
                let a = $crate::__to_array!(v, ::generated::$prec::$name::N_PARAMS, $prec)?;
                self.0.params.set_model(&a);
                Ok(())
            }
            fn param_field(&self, field: &str) -> Result<Vec<f64>, String> {
                self.0
                    .params
                    .field(field)
                    .map(|v| v.iter().map(|&x| x as f64).collect())
                    .ok_or_else(|| format!("no parameter field `{field}`"))
            }
            fn set_param_field(&mut self, field: &str, values: &[f64]) -> Result<(), String> {
                let slot = self
                    .0
                    .params
                    .field_mut(field)
                    .ok_or_else(|| format!("no parameter field `{field}`"))?;
                if slot.len() != values.len() {
                    return Err(format!(
                        "`{field}` has {} values, got {}",
                        slot.len(),
                        values.len()
                    ));
                }
                for (s, v) in slot.iter_mut().zip(values) {
                    *s = *v as $prec;
                }
                Ok(())
            }
            fn set_inhibit(&mut self, frozen: &[usize]) {
                let mut mask = ::generated::$prec::$name::StateMask::NONE;
                for &i in frozen {
                    mask.insert(i);
                }
                self.0.inhibit = mask;
            }
            fn set_row_enabled(&mut self, row: usize, enabled: bool) -> Result<(), String> {
                let r = *::generated::$prec::$name::Row::ALL
                    .get(row)
                    .ok_or_else(|| format!("no row {row}"))?;
                if enabled {
                    self.0.rows.insert(r);
                } else {
                    self.0.rows.remove(r);
                }
                Ok(())
            }
            fn predict(&mut self, dt: f64, inputs: &[f64]) -> Result<(), String> {
                let u = $crate::__to_array!(inputs, ::generated::$prec::$name::N_INPUTS, $prec)?;
                self.0
                    .predict(dt as $prec, &::generated::$prec::$name::Inputs::from_flat(&u));
                Ok(())
            }
            fn update(
                &mut self,
                row: usize,
                y: f64,
                inputs: &[f64],
            ) -> Result<Result<(f64, f64), $crate::harness::Rejection>, String> {
                use ::generated::$prec::$name::{Inputs, Reject, Row};
                let u = $crate::__to_array!(inputs, ::generated::$prec::$name::N_INPUTS, $prec)?;
                let r = *Row::ALL.get(row).ok_or_else(|| format!("no row {row}"))?;
                Ok(Self::result(
                    self.0.update_row(r, y as $prec, &Inputs::from_flat(&u)),
                ))
            }
            fn measurement_rows() -> &'static [(usize, usize)] {
                &::generated::$prec::$name::MEASUREMENT_ROWS
            }
            fn update_measurement(
                &mut self,
                m: usize,
                y: &[f64],
                inputs: &[f64],
            ) -> Result<Vec<Result<(f64, f64), $crate::harness::Rejection>>, String> {
                use ::generated::$prec::$name::{Inputs, Reject};
                let u = $crate::__to_array!(inputs, ::generated::$prec::$name::N_INPUTS, $prec)?;
                let y: Vec<$prec> = y.iter().map(|&v| v as $prec).collect();
                let mut out = vec![Err(Reject::Disabled); y.len()];
                if !self
                    .0
                    .update_measurement(m, &y, &Inputs::from_flat(&u), &mut out)
                {
                    return Err(format!("measurement {m} with {} values refused", y.len()));
                }
                Ok(out.into_iter().map(Self::result).collect())
            }
        }

        impl $wrapper {
            fn result(
                r: Result<::generated::$prec::$name::Innovation, ::generated::$prec::$name::Reject>,
            ) -> Result<(f64, f64), $crate::harness::Rejection> {
                use ::generated::$prec::$name::Reject;
                match r {
                    Ok(i) => Ok((i.nu as f64, i.s as f64)),
                    Err(Reject::NonFiniteMeasurement) => {
                        Err($crate::harness::Rejection::NonFiniteMeasurement)
                    }
                    Err(Reject::NonPositiveVariance) => {
                        Err($crate::harness::Rejection::NonPositiveVariance)
                    }
                    Err(Reject::Gate) => Err($crate::harness::Rejection::Gate),
                    Err(Reject::Disabled) => Err($crate::harness::Rejection::Disabled),
                }
            }
        }
    };
}
