//! [`DynFilter`]: every generated `f64` filter behind one object-safe trait, so the run loop,
//! the experiments and `estc run` are written once. Implemented for each
//! `generated::f64::<name>::Filter` by a macro driven by `generated::for_each_filter!`;
//! [`by_name`] looks a filter up by its spec name.

/// The spec tables written by `build.rs` (sources, block/measurement/input layouts).
#[allow(clippy::all, clippy::pedantic)]
pub(crate) mod tables {
    include!(concat!(env!("OUT_DIR"), "/spec_tables.rs"));
}

/// Why a row was not fused (the generated `Reject`, filter-independent).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Reject {
    NonFiniteMeasurement,
    NonPositiveVariance,
    Gate,
    Disabled,
}

/// A fused row's innovation `ν` and its variance `s`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Innovation {
    pub nu: f64,
    pub s: f64,
}

/// A named contiguous range of a flat vector (a state block, a measurement, an input).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Range {
    pub name: &'static str,
    pub offset: usize,
    pub len: usize,
}

fn ranges(t: &'static [(&'static str, usize, usize)]) -> Vec<Range> {
    t.iter()
        .map(|&(name, offset, len)| Range { name, offset, len })
        .collect()
}

/// One generated filter, seen through `f64` slices and indices.
pub trait DynFilter {
    /// The spec's estimator name.
    fn name(&self) -> &'static str;
    /// The spec's source text (the one `generated` was built from).
    fn source(&self) -> &'static str;
    /// `STATE_NAMES`: `<block>_<i>` per state element.
    fn state_names(&self) -> &'static [&'static str];
    /// `ROW_NAMES`: `<measurement>_<x|y|z…>` per scalar row.
    fn row_names(&self) -> &'static [&'static str];
    /// State blocks in state order.
    fn blocks(&self) -> Vec<Range>;
    /// Measurements, with their first row and row count.
    fn measurements(&self) -> Vec<Range>;
    /// Inputs, with their offset in the flat input vector.
    fn inputs(&self) -> Vec<Range>;
    /// Number of flat inputs.
    fn n_inputs(&self) -> usize;
    fn state(&self) -> &[f64];
    fn state_mut(&mut self) -> &mut [f64];
    /// `P[i][i]` (0 when out of range).
    fn variance(&self, i: usize) -> f64;
    /// Resets `P` to the diagonal `diag` (length `N_STATES`).
    fn set_diagonal_covariance(&mut self, diag: &[f64]);
    /// Names of the `Params` fields that [`DynFilter::param`] reaches.
    fn param_fields(&self) -> &'static [&'static str];
    /// A `Params` field by name: a spec parameter, `q_<block>`, `r_<meas>`, `gate_<meas>`.
    fn param(&self, field: &str) -> Option<&[f64]>;
    fn param_mut(&mut self, field: &str) -> Option<&mut [f64]>;
    /// Prediction over `dt` with the flat inputs (missing inputs are zero).
    fn predict(&mut self, dt: f64, inputs: &[f64]);
    /// Fuses row `row` (index into [`DynFilter::row_names`]).
    fn update_row(&mut self, row: usize, y: f64, inputs: &[f64]) -> Result<Innovation, Reject>;
    /// Fuses every row of measurement `name` through its vector update (the rows in order,
    /// the covariance corrected once): `out[k]` gets row `k`'s result. `false`, nothing
    /// done, for an unknown name, slices of the wrong length, or more than 8 rows.
    fn update_measurement(
        &mut self,
        name: &str,
        ys: &[f64],
        inputs: &[f64],
        out: &mut [Result<Innovation, Reject>],
    ) -> bool;
    /// Switches a row on or off (`Filter::rows`).
    fn set_row_enabled(&mut self, row: usize, on: bool);
    /// Freezes a state element or releases it (`Filter::inhibit`).
    fn set_inhibited(&mut self, state: usize, on: bool);
    /// A boxed copy.
    fn boxed_clone(&self) -> Box<dyn DynFilter + Send>;
}

macro_rules! impl_dyn_filter {
    ($name:ident) => {
        impl DynFilter for ::generated::f64::$name::Filter {
            fn name(&self) -> &'static str {
                ::generated::f64::$name::NAME
            }
            fn source(&self) -> &'static str {
                tables::$name::SOURCE
            }
            fn state_names(&self) -> &'static [&'static str] {
                &::generated::f64::$name::STATE_NAMES
            }
            fn row_names(&self) -> &'static [&'static str] {
                &::generated::f64::$name::ROW_NAMES
            }
            fn blocks(&self) -> Vec<Range> {
                ranges(tables::$name::BLOCKS)
            }
            fn measurements(&self) -> Vec<Range> {
                ranges(tables::$name::MEASUREMENTS)
            }
            fn inputs(&self) -> Vec<Range> {
                ranges(tables::$name::INPUTS)
            }
            fn n_inputs(&self) -> usize {
                ::generated::f64::$name::N_INPUTS
            }
            fn state(&self) -> &[f64] {
                &self.state.x
            }
            fn state_mut(&mut self) -> &mut [f64] {
                &mut self.state.x
            }
            fn variance(&self, i: usize) -> f64 {
                match ::generated::f64::$name::Covariance::slot(i, i) {
                    Some(s) => self.cov.p.get(s).copied().unwrap_or(0.0),
                    None => 0.0,
                }
            }
            fn set_diagonal_covariance(&mut self, diag: &[f64]) {
                self.cov.p = [0.0; ::generated::f64::$name::N_COV];
                for (i, &d) in diag.iter().enumerate() {
                    if let Some(s) = ::generated::f64::$name::Covariance::slot(i, i) {
                        if let Some(p) = self.cov.p.get_mut(s) {
                            *p = d;
                        }
                    }
                }
            }
            fn param_fields(&self) -> &'static [&'static str] {
                &::generated::f64::$name::Params::FIELDS
            }
            fn param(&self, field: &str) -> Option<&[f64]> {
                self.params.field(field)
            }
            fn param_mut(&mut self, field: &str) -> Option<&mut [f64]> {
                self.params.field_mut(field)
            }
            fn predict(&mut self, dt: f64, inputs: &[f64]) {
                let inputs = $name::inputs(inputs);
                ::generated::f64::$name::Filter::predict(self, dt, &inputs);
            }
            fn update_row(
                &mut self,
                row: usize,
                y: f64,
                inputs: &[f64],
            ) -> Result<Innovation, Reject> {
                use ::generated::f64::$name::Row;
                let Some(&r) = Row::ALL.get(row) else {
                    return Err(Reject::Disabled);
                };
                let inputs = $name::inputs(inputs);
                $name::result(::generated::f64::$name::Filter::update_row(
                    self, r, y, &inputs,
                ))
            }
            fn update_measurement(
                &mut self,
                name: &str,
                ys: &[f64],
                inputs: &[f64],
                out: &mut [Result<Innovation, Reject>],
            ) -> bool {
                use ::generated::f64::$name::{Reject as R, MEASUREMENT_NAMES};
                let Some(m) = MEASUREMENT_NAMES.iter().position(|&n| n == name) else {
                    return false;
                };
                let mut results = [Err(R::Disabled); 8];
                let (Some(results), true) = (results.get_mut(..ys.len()), ys.len() == out.len())
                else {
                    return false;
                };
                let inputs = $name::inputs(inputs);
                if !::generated::f64::$name::Filter::update_measurement(
                    self, m, ys, &inputs, results,
                ) {
                    return false;
                }
                for (o, r) in out.iter_mut().zip(results.iter()) {
                    *o = $name::result(*r);
                }
                true
            }
            fn set_row_enabled(&mut self, row: usize, on: bool) {
                use ::generated::f64::$name::Row;
                if let Some(&r) = Row::ALL.get(row) {
                    if on {
                        self.rows.insert(r);
                    } else {
                        self.rows.remove(r);
                    }
                }
            }
            fn set_inhibited(&mut self, state: usize, on: bool) {
                if on {
                    self.inhibit.insert(state);
                } else {
                    self.inhibit.remove(state);
                }
            }
            fn boxed_clone(&self) -> Box<dyn DynFilter + Send> {
                Box::new(*self)
            }
        }

        mod $name {
            /// The generated row result in the runtime's terms.
            pub(super) fn result(
                r: Result<::generated::f64::$name::Innovation, ::generated::f64::$name::Reject>,
            ) -> Result<super::Innovation, super::Reject> {
                use ::generated::f64::$name::Reject as R;
                match r {
                    Ok(i) => Ok(super::Innovation { nu: i.nu, s: i.s }),
                    Err(R::NonFiniteMeasurement) => Err(super::Reject::NonFiniteMeasurement),
                    Err(R::NonPositiveVariance) => Err(super::Reject::NonPositiveVariance),
                    Err(R::Gate) => Err(super::Reject::Gate),
                    Err(R::Disabled) => Err(super::Reject::Disabled),
                }
            }

            /// The generated `Inputs` from a flat slice (missing elements are zero).
            pub(super) fn inputs(flat: &[f64]) -> ::generated::f64::$name::Inputs {
                let mut a = [0.0; ::generated::f64::$name::N_INPUTS];
                for (slot, v) in a.iter_mut().zip(flat) {
                    *slot = *v;
                }
                ::generated::f64::$name::Inputs::from_flat(&a)
            }
        }
    };
}

generated::for_each_filter!(impl_dyn_filter);

/// The names of every built-in (generated) filter.
pub fn names() -> Vec<&'static str> {
    let mut v: Vec<&'static str> = Vec::new();
    macro_rules! push {
        ($n:ident) => {
            v.push(stringify!($n));
        };
    }
    generated::for_each_filter!(push);
    v
}

/// A fresh built-in filter (spec defaults) by spec name.
pub fn by_name(name: &str) -> Option<Box<dyn DynFilter + Send>> {
    macro_rules! arm {
        ($n:ident) => {
            if name == stringify!($n) {
                return Some(Box::new(::generated::f64::$n::Filter::new()));
            }
        };
    }
    generated::for_each_filter!(arm);
    None
}

/// Index of a state element by name (`q_0`).
pub fn state_index(f: &dyn DynFilter, name: &str) -> Option<usize> {
    f.state_names().iter().position(|n| *n == name)
}

/// Index of a row by name (`accel_y`).
pub fn row_index(f: &dyn DynFilter, name: &str) -> Option<usize> {
    f.row_names().iter().position(|n| *n == name)
}

/// The state indices a name selects: a block (`b_g`: all its elements) or an element (`b_g_2`).
pub fn select_states(f: &dyn DynFilter, name: &str) -> Option<Vec<usize>> {
    if let Some(b) = f.blocks().into_iter().find(|b| b.name == name) {
        return Some((b.offset..b.offset + b.len).collect());
    }
    state_index(f, name).map(|i| vec![i])
}

/// The row indices a name selects: a measurement (`accel`) or a row (`accel_z`).
pub fn select_rows(f: &dyn DynFilter, name: &str) -> Option<Vec<usize>> {
    if let Some(m) = f.measurements().into_iter().find(|m| m.name == name) {
        return Some((m.offset..m.offset + m.len).collect());
    }
    row_index(f, name).map(|i| vec![i])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_filter_is_reachable_by_name_and_consistent_with_its_tables() {
        let names = names();
        assert_eq!(names.len(), 7);
        for n in names {
            let f = by_name(n).expect("built-in");
            assert_eq!(f.name(), n);
            let blocks: usize = f.blocks().iter().map(|b| b.len).sum();
            assert_eq!(blocks, f.state_names().len(), "{n}");
            let rows: usize = f.measurements().iter().map(|m| m.len).sum();
            assert_eq!(rows, f.row_names().len(), "{n}");
            for field in f.param_fields() {
                assert!(f.param(field).is_some(), "{n}.{field}");
            }
        }
        assert!(by_name("nope").is_none());
    }

    #[test]
    fn param_fields_read_the_spec_defaults_and_write_through() {
        let mut f = by_name("tracking").expect("tracking");
        assert_eq!(f.param("g0"), Some(&[9.81][..]));
        assert_eq!(f.param("r_mag"), Some(&[1e-3, 1e-3, 1e-3][..]));
        assert_eq!(f.param("gate_gyro"), Some(&[f64::INFINITY][..]));
        if let Some(q) = f.param_mut("q_b_g") {
            q[1] = 5.0;
        }
        assert_eq!(f.param("q_b_g"), Some(&[1e-8, 5.0, 1e-8][..]));
        assert_eq!(select_states(&*f, "b_g"), Some(vec![16, 17, 18]));
        assert_eq!(select_rows(&*f, "accel_z"), Some(vec![5]));
    }
}
