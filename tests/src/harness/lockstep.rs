//! Two filters of the same spec and precision run side by side and compared bit for bit
//! after every call: the IR interpreter against the compiled Rust module
//! (`tests/tests/interpreter.rs`), the C filter against the same module
//! (`tests/tests/c_backend.rs`).
//!
//! - [`lockstep`]: a random sequence of [`STEPS`] calls — predictions with random inputs,
//!   scalar rows and vector updates with realistic measurements (the row's prediction plus
//!   noise of its innovation's size), rows switched off, states inhibited, non-finite and
//!   absurd measurements, tight gates — comparing results, state and packed covariance
//!   after every call, and checking that the sequence went through the accepted path and
//!   every rejection;
//! - [`equivalence_cases`]: the equivalence tests' random configurations loaded into both,
//!   then predict, every row (with and without inhibited states) and every vector update.

use estimator_core::filter::RowResult;
use estimator_core::{Filter, Reject, Scalar};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use super::cases::{measurement, spec_for};
use super::{view, EquivCase};

/// Calls of one [`lockstep`] sequence.
pub const STEPS: usize = 1000;

/// Configurations of [`equivalence_cases`] per spec and precision.
pub const CASES: u64 = 40;

fn bits<S: Scalar>(v: &[S]) -> Vec<u64> {
    v.iter().map(|x| x.to_f64().to_bits()).collect()
}

/// A row result as bits (the innovation and its variance) or the reject reason.
pub fn result_bits<S: Scalar>(r: &RowResult<S>) -> Result<(u64, u64), Reject> {
    r.map(|i| (i.nu.to_f64().to_bits(), i.s.to_f64().to_bits()))
}

/// Asserts the two filters hold the same bits.
pub fn same<S: Scalar>(a: &dyn Filter<Scalar = S>, b: &dyn Filter<Scalar = S>, what: &str) {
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

/// Sets every `quat` input (four elements) to the filter's attitude, as the run loop sets
/// a `compass` measurement's attitude input before each sample (a random quaternion
/// there is no state the filter is ever in: its model is the turn from it to the state).
fn attitude_inputs<S: Scalar, F: Filter<Scalar = S>>(f: &F, inputs: &mut [S]) {
    let Some(&(offset, 4)) = f.quaternion_blocks().first() else {
        return;
    };
    let q: Vec<S> = f.state().iter().skip(offset).take(4).copied().collect();
    for span in (0..).map_while(|k| f.input(k)).filter(|s| s.len == 4) {
        for (slot, v) in inputs.iter_mut().skip(span.offset).zip(&q) {
            *slot = *v;
        }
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

/// Runs `a` (the reference: it chooses the measurements) and `b` through the same
/// random sequence of `seed`; panics at the first call after which they differ.
pub fn lockstep<S, A, B>(mut a: A, mut b: B, name: &str, seed: u64)
where
    S: Scalar,
    A: Filter<Scalar = S> + Clone,
    B: Filter<Scalar = S>,
{
    let mut tally = Tally::default();
    same(&a, &b, &format!("{name}: initial"));
    let mut rng = StdRng::seed_from_u64(seed);
    let (n, rows, meas) = (a.state().len(), a.row_count(), a.measurement_count());
    assert_eq!(
        (n, rows, meas),
        (b.state().len(), b.row_count(), b.measurement_count()),
        "{name}: sizes"
    );
    let dt = S::from_f64(0.04);
    for step in 0..STEPS {
        let mut inputs: Vec<S> = (0..a.input_len())
            .map(|_| S::from_f64(rng.random_range(-1.0..1.0)))
            .collect();
        attitude_inputs(&a, &mut inputs);
        let what = format!("{name} {} step {step}", S::NAME);
        match rng.random_range(0..10) {
            0..=2 => {
                a.predict(dt, &inputs);
                b.predict(dt, &inputs);
            }
            3 if rows > 0 => {
                let row = rng.random_range(0..rows);
                let on = rng.random_bool(0.8);
                a.set_row_enabled(row, on);
                b.set_row_enabled(row, on);
            }
            4 if n > 0 => {
                let i = rng.random_range(0..n);
                let on = rng.random_bool(0.3);
                a.set_inhibited(i, on);
                b.set_inhibited(i, on);
            }
            5 if meas > 0 => {
                let m = rng.random_range(0..meas);
                let span = a.measurement(m).expect("measurement");
                let mut ys: Vec<S> = (0..span.len)
                    .map(|k| realistic(&a, span.offset + k, &inputs, &mut rng))
                    .collect();
                if rng.random_bool(0.05) {
                    ys[0] = S::from_f64(f64::NAN);
                } else if rng.random_bool(0.05) {
                    // Finite and absurd: out of every shipped spec's plausibility bound.
                    ys[0] = S::from_f64(1e30);
                }
                let mut out_a = vec![Err(Reject::Disabled); span.len];
                let mut out_b = out_a.clone();
                let ok_a = a.update_measurement(m, &ys, &inputs, &mut out_a);
                let ok_b = b.update_measurement(m, &ys, &inputs, &mut out_b);
                assert_eq!(ok_a, ok_b, "{what}");
                out_a.iter().for_each(|r| tally.count(r));
                let ra: Vec<_> = out_a.iter().map(result_bits).collect();
                let rb: Vec<_> = out_b.iter().map(result_bits).collect();
                assert_eq!(ra, rb, "{what}: vector results");
            }
            6 if meas > 0 => {
                // A tight gate on one measurement, or none.
                let m = rng.random_range(0..meas);
                let field = format!("gate_{}", a.measurement(m).expect("m").name);
                let gate = S::from_f64(if rng.random_bool(0.5) {
                    1.0
                } else {
                    f64::INFINITY
                });
                a.param_mut(&field).expect("gate")[0] = gate;
                b.param_mut(&field).expect("gate")[0] = gate;
            }
            _ if rows > 0 => {
                let row = rng.random_range(0..rows);
                let y = realistic(&a, row, &inputs, &mut rng);
                let ra = a.update_row(row, y, &inputs);
                let rb = b.update_row(row, y, &inputs);
                tally.count(&ra);
                assert_eq!(result_bits(&ra), result_bits(&rb), "{what}: row {row}");
            }
            _ => {}
        }
        same(&a, &b, &what);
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

/// The equivalence tests' random configurations (`EquivCase`: unit quaternions, SPD
/// covariances on the pattern, parameters, noises, gates, period, inputs), loaded into
/// both: predict, every row (a measurement near the reference's `h(x)`), every vector
/// update, and every row again with a random set of states inhibited — the same bits.
/// Returns the number of functions compared.
pub fn equivalence_cases<S, A, B>(a: &A, b: &B, name: &str) -> usize
where
    S: Scalar,
    A: Filter<Scalar = S> + Clone,
    B: Filter<Scalar = S> + Clone,
{
    let (model, pattern, rows) = spec_for(name, a).unwrap_or_else(|e| panic!("{e}"));
    let mut compared = 0;
    for seed in 0..CASES {
        let case = EquivCase::new(&model, &pattern, seed).rounded::<S>();
        let load_a = case.load(a, &model, &pattern).expect("loads");
        let load_b = case.load(b, &model, &pattern).expect("loads");
        let what = format!("{name} {} case {seed}", S::NAME);
        same(&load_a, &load_b, &what);
        let reference = case.reference(&model);
        let mut rng = StdRng::seed_from_u64(seed);
        let inputs: Vec<S> = case.inputs.iter().map(|&v| S::from_f64(v)).collect();
        let (mut pa, mut pb) = (load_a.clone(), load_b.clone());
        pa.predict(S::from_f64(case.dt), &inputs);
        pb.predict(S::from_f64(case.dt), &inputs);
        same(&pa, &pb, &format!("{what}: predict"));
        let ys: Vec<S> = rows
            .iter()
            .map(|row| {
                let r = case.r[row.meas][row.row];
                S::from_f64(measurement(&reference, *row, r, &mut rng).expect("h(x)"))
            })
            .collect();
        let frozen: Vec<usize> = (0..load_a.state().len())
            .filter(|_| rng.random_bool(0.2))
            .collect();
        for inhibited in [false, true] {
            for (k, &y) in ys.iter().enumerate() {
                let (mut fa, mut fb) = (load_a.clone(), load_b.clone());
                if inhibited {
                    view::set_inhibited_states(&mut fa, &frozen);
                    view::set_inhibited_states(&mut fb, &frozen);
                }
                let (ra, rb) = (fa.update_row(k, y, &inputs), fb.update_row(k, y, &inputs));
                let what = format!("{what}: row {k}, inhibited {inhibited}");
                assert_eq!(result_bits(&ra), result_bits(&rb), "{what}");
                same(&fa, &fb, &what);
            }
        }
        for m in 0..load_a.measurement_count() {
            let span = load_a.measurement(m).expect("measurement");
            let y = &ys[span.offset..span.offset + span.len];
            let (mut fa, mut fb) = (load_a.clone(), load_b.clone());
            let mut out_a = vec![Err(Reject::Disabled); span.len];
            let mut out_b = out_a.clone();
            assert!(fa.update_measurement(m, y, &inputs, &mut out_a));
            assert!(fb.update_measurement(m, y, &inputs, &mut out_b));
            let ra: Vec<_> = out_a.iter().map(result_bits).collect();
            let rb: Vec<_> = out_b.iter().map(result_bits).collect();
            let what = format!("{what}: measurement {m}");
            assert_eq!(ra, rb, "{what}");
            same(&fa, &fb, &what);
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
    compared
}
