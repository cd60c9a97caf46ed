//! The filters the runtime runs, in `f64`, behind [`DynFilter`]: any
//! [`estimator_core::Filter`] — a compiled `generated::f64::<name>::Filter` ([`compiled`],
//! with the `compiled` feature) or the IR interpreter of any checked spec
//! ([`interpreted`]); [`by_name`] gives a built-in filter either way — plus the by-name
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

/// The error-state quaternions of `f` (`error_state = true;`), by first element: the
/// renormalised blocks of four whose first element has no covariance entry. Their
/// covariance is that of the rotation error δθ in body axes, at the indices of the other
/// three; an additive quaternion has a variance on every component.
pub fn error_state_blocks(f: &dyn DynFilter) -> Vec<usize> {
    f.quaternion_blocks()
        .iter()
        .filter(|&&(o, len)| len == 4 && f.covariance_slot(o, o).is_none())
        .map(|&(o, _)| o)
        .collect()
}

/// One variance column of an estimate file: its name and the state whose variance it is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct VarianceColumn {
    pub name: String,
    pub state: usize,
}

/// The variance columns of `f`'s estimate files: `var_<name>` per state element, except
/// that an error-state quaternion `<block>` ([`error_state_blocks`]) has the three
/// `var_dtheta_<block>_<l>` (δθ about body axis l, rad²) and none for `<block>_0`.
pub fn variance_columns(f: &dyn DynFilter) -> Vec<VarianceColumn> {
    let blocks = f.blocks();
    let error_state: Vec<(usize, &str)> = error_state_blocks(f)
        .into_iter()
        .filter_map(|o| Some((o, blocks.iter().find(|b| b.offset == o)?.name.as_str())))
        .collect();
    let names = f.state_names();
    let column = |(i, name): (usize, &&str)| {
        let name = match error_state.iter().find(|(o, _)| (*o..*o + 4).contains(&i)) {
            Some((o, _)) if i == *o => return None,
            Some((o, block)) => format!("var_dtheta_{block}_{}", i - o - 1),
            None => format!("var_{name}"),
        };
        Some(VarianceColumn { name, state: i })
    };
    names.iter().enumerate().filter_map(column).collect()
}

/// The columns of `f`'s estimate files: the state names, then [`variance_columns`].
pub fn estimate_columns_of(f: &dyn DynFilter) -> Vec<String> {
    let vars = variance_columns(f).into_iter().map(|v| v.name);
    f.state_names()
        .into_iter()
        .map(str::to_owned)
        .chain(vars)
        .collect()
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

/// A fresh built-in filter (spec defaults) by spec name: its compiled module when this
/// build has them ([`compiled`]), else the interpreter of its shipped spec (the same
/// operations, bit for bit).
pub fn by_name(name: &str) -> Option<Box<dyn DynFilter + Send>> {
    compiled(name).or_else(|| {
        let spec = estimator_spec::shipped::find(name)?;
        let model = estimator_spec::parse_str(&format!("{name}.est"), spec.source).ok()?;
        Some(interpreted(&model))
    })
}

/// A fresh built-in filter's compiled module (`generated::f64::<name>`), when this build
/// has the compiled filters (the `compiled` feature).
#[cfg(feature = "compiled")]
pub fn compiled(name: &str) -> Option<Box<dyn DynFilter + Send>> {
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

/// Without the `compiled` feature there are no compiled modules: every filter is
/// interpreted.
#[cfg(not(feature = "compiled"))]
pub fn compiled(_name: &str) -> Option<Box<dyn DynFilter + Send>> {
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

    /// For every shipped spec, compiled and interpreted: the error-state quaternions found
    /// from the covariance layout are the spec's `error_state = true;` blocks, and its
    /// estimate columns name δθ's three variances for each of them and no `var_<q>_*`.
    #[test]
    fn error_state_quaternions_get_rotation_error_variance_columns() {
        let mut error_state_specs = 0;
        for spec in estimator_spec::shipped::SHIPPED {
            let model = estimator_spec::parse_str(spec.file, spec.source)
                .unwrap_or_else(|d| panic!("{}: {d:?}", spec.file));
            let declared: Vec<(usize, &str)> = model
                .states
                .iter()
                .filter(|b| b.error_state)
                .map(|b| (b.offset, b.name.as_str()))
                .collect();
            let offsets: Vec<usize> = declared.iter().map(|d| d.0).collect();
            error_state_specs += usize::from(!offsets.is_empty());
            for f in [by_name(spec.name).expect("built-in"), interpreted(&model)] {
                assert_eq!(error_state_blocks(&*f), offsets, "{}", spec.name);
                let columns = estimate_columns_of(&*f);
                let n = f.state_names().len();
                assert_eq!(columns.len(), 2 * n - offsets.len(), "{}", spec.name);
                for (_, q) in &declared {
                    for l in 0..3 {
                        let c = format!("var_dtheta_{q}_{l}");
                        assert!(columns.contains(&c), "{}: no {c}", spec.name);
                    }
                    let prefix = format!("var_{q}_");
                    let stray = columns.iter().find(|c| c.starts_with(&prefix));
                    assert!(stray.is_none(), "{}: {stray:?}", spec.name);
                }
            }
        }
        assert!(
            error_state_specs >= 2,
            "tracking_es and orientation_es at least"
        );
        let additive = by_name("tracking").expect("tracking");
        assert!(estimate_columns_of(&*additive).contains(&"var_q_0".to_owned()));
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
