//! The filters the runtime runs, in `f64`, behind [`DynFilter`]: any
//! [`estimator_core::Filter`] — a compiled `generated::f64::<name>::Filter` ([`by_name`])
//! or the IR interpreter of any checked spec ([`interpreted`]) — plus the by-name
//! look-ups the run config needs.

use codegen::interp::Interpreter;
use codegen::lower::program::{self, RankOneStyle};
use codegen::lower::LoweredFilter;
pub use estimator_core::{Filter, Reject, Span};
use estimator_spec::model::Estimator;
use estimator_spec::shipped::SHIPPED;

/// A fused row's innovation `ν` and its variance `s`.
pub type Innovation = estimator_core::Innovation<f64>;

/// A named contiguous range of a flat vector (a state block, a measurement, an input).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Range {
    pub name: String,
    pub offset: usize,
    pub len: usize,
}

/// A filter the runtime runs: `f64`, sendable, clonable into a box, with the list views
/// the run loop and the config use.
pub trait DynFilter: Filter<Scalar = f64> + Send {
    /// A boxed copy.
    fn boxed_clone(&self) -> Box<dyn DynFilter + Send>;

    /// `<block>_<i>` per state element.
    fn state_names(&self) -> Vec<&str> {
        (0..self.state().len())
            .filter_map(|i| self.state_name(i))
            .collect()
    }
    /// `<measurement>_<x|y|z…>` per scalar row.
    fn row_names(&self) -> Vec<&str> {
        (0..self.row_count())
            .filter_map(|r| self.row_name(r))
            .collect()
    }
    /// State blocks in state order.
    fn blocks(&self) -> Vec<Range> {
        ranges((0..).map_while(|k| self.block(k)))
    }
    /// Measurements, with their first row and row count.
    fn measurements(&self) -> Vec<Range> {
        ranges((0..).map_while(|m| self.measurement(m)))
    }
    /// Inputs, with their offset in the flat input vector.
    fn inputs(&self) -> Vec<Range> {
        ranges((0..).map_while(|k| self.input(k)))
    }
    /// Number of flat inputs.
    fn n_inputs(&self) -> usize {
        self.input_len()
    }
    /// `P[i][i]` (0 when out of range).
    fn variance(&self, i: usize) -> f64 {
        self.covariance_entry(i, i)
    }
    /// Names of the parameter fields that [`Filter::param`] reaches.
    fn param_fields(&self) -> Vec<&str> {
        (0..self.param_count())
            .filter_map(|k| self.param_name(k))
            .collect()
    }
}

impl<T: Filter<Scalar = f64> + Clone + Send + 'static> DynFilter for T {
    fn boxed_clone(&self) -> Box<dyn DynFilter + Send> {
        Box::new(self.clone())
    }
}

fn ranges<'a>(spans: impl Iterator<Item = Span<'a>>) -> Vec<Range> {
    spans
        .map(|s| Range {
            name: s.name.to_owned(),
            offset: s.offset,
            len: s.len,
        })
        .collect()
}

/// The names of every built-in (compiled) filter.
pub fn names() -> Vec<&'static str> {
    SHIPPED.iter().map(|s| s.name).collect()
}

/// The spec source a built-in filter was compiled from.
pub fn builtin_source(name: &str) -> Option<&'static str> {
    estimator_spec::shipped::find(name).map(|s| s.source)
}

/// A fresh built-in filter (spec defaults) by spec name: the compiled code.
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

/// Any checked spec, run by the IR interpreter (the same operations as its compiled
/// module would perform, bit for bit).
pub fn interpreted(spec: &Estimator) -> Box<dyn DynFilter + Send> {
    let lf = LoweredFilter::new(spec);
    let ir = program::build(&lf, RankOneStyle::DEFAULT);
    Box::new(Interpreter::<f64>::new(&lf, &ir))
}

/// Index of a state element by name (`q_0`).
pub fn state_index(f: &dyn DynFilter, name: &str) -> Option<usize> {
    Filter::state_index(f, name)
}

/// Index of a row by name (`accel_y`).
pub fn row_index(f: &dyn DynFilter, name: &str) -> Option<usize> {
    Filter::row_index(f, name)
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
        // One built-in per shipped spec.
        assert_eq!(names.len(), estimator_spec::shipped::SHIPPED.len());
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
        assert_eq!(f.param("gate_gyro"), Some(&[25.0][..]));
        if let Some(q) = f.param_mut("q_b_g") {
            q[1] = 5.0;
        }
        assert_eq!(f.param("q_b_g"), Some(&[1e-8, 5.0, 1e-8][..]));
        assert_eq!(select_states(&*f, "b_g"), Some(vec![16, 17, 18]));
        assert_eq!(select_rows(&*f, "accel_z"), Some(vec![5]));
    }
}
