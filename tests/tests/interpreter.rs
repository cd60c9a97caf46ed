//! The IR interpreter against the compiled module of the same spec and precision, for
//! every shipped spec in f64 and f32: 0 ULP, on the equivalence tests' configurations
//! (every function from each) and over a random sequence. The sequence runs both side by
//! side —
//! predictions with random inputs, scalar rows and vector updates with realistic
//! measurements (the row's prediction plus noise of its innovation's size), some rows
//! switched off, some states inhibited, non-finite measurements, tight gates — and after
//! every call the results, the state and the packed covariance must be the same bits.

use codegen::interp::Interpreter;
use codegen::lower::program::{self, RankOneStyle};
use codegen::lower::LoweredFilter;
use estimator_core::filter::RowResult;
use estimator_core::{Filter, Scalar};
use estimator_tests::harness::cases::{measurement, spec_for};
use estimator_tests::harness::{view, EquivCase};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

const STEPS: usize = 1000;

fn spec_path(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../estimator-spec/specs")
        .join(format!("{name}.est"))
}

/// The interpreter of a shipped spec, lowered as `generated`'s build script lowers it.
fn interpreter<S: Scalar>(name: &str) -> Interpreter<S> {
    let spec = estimator_spec::load_file(&spec_path(name)).expect("shipped spec");
    let lf = LoweredFilter::new(&spec);
    let style = if generated::RANK_ONE_LOOPED {
        RankOneStyle::Looped
    } else {
        RankOneStyle::DEFAULT
    };
    Interpreter::new(&lf, &program::build(&lf, style))
}

fn bits<S: Scalar>(v: &[S]) -> Vec<u64> {
    v.iter().map(|x| x.to_f64().to_bits()).collect()
}

fn result_bits<S: Scalar>(r: &RowResult<S>) -> Result<(u64, u64), estimator_core::Reject> {
    r.map(|i| (i.nu.to_f64().to_bits(), i.s.to_f64().to_bits()))
}

/// Asserts the two filters hold the same bits.
fn same<S: Scalar>(a: &dyn Filter<Scalar = S>, b: &dyn Filter<Scalar = S>, what: &str) {
    assert_eq!(bits(a.state()), bits(b.state()), "{what}: state");
    assert_eq!(
        bits(a.covariance()),
        bits(b.covariance()),
        "{what}: covariance"
    );
}

/// A measurement for row `row` near what the filter predicts: `h + n·√s`, n in ±1.
fn realistic<S: Scalar, F: Filter<Scalar = S> + Clone>(
    f: &F,
    row: usize,
    inputs: &[S],
    rng: &mut StdRng,
) -> S {
    let mut probe = f.clone();
    probe.set_row_enabled(row, true);
    match probe.update_row(row, S::ZERO, inputs) {
        Ok(i) => {
            let h = -i.nu.to_f64();
            let sd = i.s.to_f64().max(0.0).sqrt();
            S::from_f64(h + rng.random_range(-1.0..1.0) * sd)
        }
        Err(_) => S::from_f64(rng.random_range(-1.0..1.0)),
    }
}

/// What the sequence exercised: accepted rows, and rejections by reason.
#[derive(Default)]
struct Tally {
    accepted: usize,
    rejected: std::collections::BTreeMap<String, usize>,
}

impl Tally {
    fn count<S: Scalar>(&mut self, r: &RowResult<S>) {
        match r {
            Ok(_) => self.accepted += 1,
            Err(e) => *self.rejected.entry(format!("{e:?}")).or_default() += 1,
        }
    }
}

fn lockstep<S: Scalar, F: Filter<Scalar = S> + Clone>(mut compiled: F, name: &str, seed: u64) {
    let mut tally = Tally::default();
    let mut interp = interpreter::<S>(name);
    same(&compiled, &interp, &format!("{name}: initial"));
    let mut rng = StdRng::seed_from_u64(seed);
    let (n, rows, meas) = (
        compiled.state().len(),
        compiled.row_count(),
        compiled.measurement_count(),
    );
    let dt = S::from_f64(0.04);
    for step in 0..STEPS {
        let inputs: Vec<S> = (0..compiled.input_len())
            .map(|_| S::from_f64(rng.random_range(-1.0..1.0)))
            .collect();
        let what = format!("{name} {} step {step}", S::NAME);
        match rng.random_range(0..10) {
            0..=2 => {
                compiled.predict(dt, &inputs);
                interp.predict(dt, &inputs);
            }
            3 if rows > 0 => {
                let row = rng.random_range(0..rows);
                let on = rng.random_bool(0.8);
                compiled.set_row_enabled(row, on);
                interp.set_row_enabled(row, on);
            }
            4 if n > 0 => {
                let i = rng.random_range(0..n);
                let on = rng.random_bool(0.3);
                compiled.set_inhibited(i, on);
                interp.set_inhibited(i, on);
            }
            5 if meas > 0 => {
                let m = rng.random_range(0..meas);
                let span = compiled.measurement(m).expect("measurement");
                let mut ys: Vec<S> = (0..span.len)
                    .map(|k| realistic(&compiled, span.offset + k, &inputs, &mut rng))
                    .collect();
                if rng.random_bool(0.05) {
                    ys[0] = S::from_f64(f64::NAN);
                } else if rng.random_bool(0.05) {
                    // Finite and absurd: out of every shipped spec's plausibility bound.
                    ys[0] = S::from_f64(1e30);
                }
                let mut out_c = vec![Err(estimator_core::Reject::Disabled); span.len];
                let mut out_i = out_c.clone();
                let ok_c = compiled.update_measurement(m, &ys, &inputs, &mut out_c);
                let ok_i = interp.update_measurement(m, &ys, &inputs, &mut out_i);
                assert_eq!(ok_c, ok_i, "{what}");
                out_c.iter().for_each(|r| tally.count(r));
                let rc: Vec<_> = out_c.iter().map(result_bits).collect();
                let ri: Vec<_> = out_i.iter().map(result_bits).collect();
                assert_eq!(rc, ri, "{what}: vector results");
            }
            6 if meas > 0 => {
                // A tight gate on one measurement, or none.
                let m = rng.random_range(0..meas);
                let field = format!("gate_{}", compiled.measurement(m).expect("m").name);
                let gate = S::from_f64(if rng.random_bool(0.5) {
                    1.0
                } else {
                    f64::INFINITY
                });
                compiled.param_mut(&field).expect("gate")[0] = gate;
                interp.param_mut(&field).expect("gate")[0] = gate;
            }
            _ if rows > 0 => {
                let row = rng.random_range(0..rows);
                let y = realistic(&compiled, row, &inputs, &mut rng);
                let rc = compiled.update_row(row, y, &inputs);
                let ri = interp.update_row(row, y, &inputs);
                tally.count(&rc);
                assert_eq!(result_bits(&rc), result_bits(&ri), "{what}: row {row}");
            }
            _ => {}
        }
        same(&compiled, &interp, &what);
    }
    // The sequence went through the accepted paths and every rejection the rows have.
    let what = format!(
        "{name} {}: {} accepted, {:?}",
        S::NAME,
        tally.accepted,
        tally.rejected
    );
    assert!(tally.accepted > 200, "{what}");
    for reason in ["Disabled", "Gate", "NonFiniteMeasurement", "OutOfRange"] {
        assert!(tally.rejected.get(reason).is_some_and(|&c| c > 0), "{what}");
    }
}

/// Configurations of the equivalence tests per spec and precision.
const CASES: u64 = 40;

/// The equivalence tests' random configurations (`EquivCase`: unit quaternions, SPD
/// covariances on the pattern, parameters, noises, gates, period, inputs), loaded into
/// both: predict, every row (a measurement near the reference's `h(x)`), every vector
/// update, and every row again with a random set of states inhibited — the same bits.
fn equivalence_cases<S: Scalar, F: Filter<Scalar = S> + Clone>(compiled: &F, name: &str) {
    let interp = interpreter::<S>(name);
    let (model, pattern, rows) = spec_for(name, compiled).unwrap_or_else(|e| panic!("{e}"));
    let mut compared = 0;
    for seed in 0..CASES {
        let case = EquivCase::new(&model, &pattern, seed).rounded::<S>();
        let load_c = case.load(compiled, &model, &pattern).expect("loads");
        let load_i = case.load(&interp, &model, &pattern).expect("loads");
        let what = format!("{name} {} case {seed}", S::NAME);
        same(&load_c, &load_i, &what);
        let reference = case.reference(&model);
        let mut rng = StdRng::seed_from_u64(seed);
        let inputs: Vec<S> = case.inputs.iter().map(|&v| S::from_f64(v)).collect();
        let (mut c, mut i) = (load_c.clone(), load_i.clone());
        c.predict(S::from_f64(case.dt), &inputs);
        i.predict(S::from_f64(case.dt), &inputs);
        same(&c, &i, &format!("{what}: predict"));
        let ys: Vec<S> = rows
            .iter()
            .map(|row| {
                let r = case.r[row.meas][row.row];
                S::from_f64(measurement(&reference, *row, r, &mut rng).expect("h(x)"))
            })
            .collect();
        let frozen: Vec<usize> = (0..load_c.state().len())
            .filter(|_| rng.random_bool(0.2))
            .collect();
        for inhibited in [false, true] {
            for (k, &y) in ys.iter().enumerate() {
                let (mut c, mut i) = (load_c.clone(), load_i.clone());
                if inhibited {
                    view::set_inhibited_states(&mut c, &frozen);
                    view::set_inhibited_states(&mut i, &frozen);
                }
                let (rc, ri) = (c.update_row(k, y, &inputs), i.update_row(k, y, &inputs));
                let what = format!("{what}: row {k}, inhibited {inhibited}");
                assert_eq!(result_bits(&rc), result_bits(&ri), "{what}");
                same(&c, &i, &what);
            }
        }
        for m in 0..load_c.measurement_count() {
            let span = load_c.measurement(m).expect("measurement");
            let y = &ys[span.offset..span.offset + span.len];
            let (mut c, mut i) = (load_c.clone(), load_i.clone());
            let mut out_c = vec![Err(estimator_core::Reject::Disabled); span.len];
            let mut out_i = out_c.clone();
            assert!(c.update_measurement(m, y, &inputs, &mut out_c));
            assert!(i.update_measurement(m, y, &inputs, &mut out_i));
            let rc: Vec<_> = out_c.iter().map(result_bits).collect();
            let ri: Vec<_> = out_i.iter().map(result_bits).collect();
            let what = format!("{what}: measurement {m}");
            assert_eq!(rc, ri, "{what}");
            same(&c, &i, &what);
            compared += 1;
        }
        compared += 1 + 2 * ys.len();
    }
    // predict, every row twice and every measurement, for every configuration.
    assert!(
        compared >= CASES as usize * 3,
        "{name}: {compared} functions compared"
    );
    eprintln!("{name} {}: {compared} functions compared", S::NAME);
}

macro_rules! lockstep_test {
    ($name:ident) => {
        #[test]
        fn $name() {
            let name = stringify!($name);
            lockstep::<f64, _>(generated::f64::$name::Filter::new(), name, 1);
            lockstep::<f32, _>(generated::f32::$name::Filter::new(), name, 2);
            equivalence_cases::<f64, _>(&generated::f64::$name::Filter::new(), name);
            equivalence_cases::<f32, _>(&generated::f32::$name::Filter::new(), name);
        }
    };
}

generated::for_each_filter!(lockstep_test);
