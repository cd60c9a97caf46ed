//! A long run of every generated filter (f64) next to the reference: [`STEPS`] random
//! steps, a prediction or one random row fused with a measurement of realistic noise
//! (`h(x) + √r·n`, n standard normal), fresh random inputs at every step. The verdicts
//! (accepted, or the same rejection) must agree at every step, the innovations at every
//! accepted update, and x and all of P at every checkpoint and at the end.

use estimator_core::Filter;
use estimator_tests::harness::cases::spec_for;
use estimator_tests::harness::compare::{cov_deviation, state_deviation};
use estimator_tests::harness::view::{self, reject_of_reference};
use estimator_tests::harness::{Deviation, EquivCase, Tolerance};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

const STEPS: usize = 2000;
const CHECKPOINT_EVERY: usize = 250;
/// Rounding differences of 1e-16 per step, carried through a filter that forgets them
/// (its error dynamics are contracting): far below 1e-8 after 2,000 steps.
const TOL: Tolerance = Tolerance(1e-8);

/// A standard normal sample (Box–Muller).
fn normal(rng: &mut StdRng) -> f64 {
    let u1: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
    let u2: f64 = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

fn run_sequence<F: Filter + Clone>(name: &str, fresh: &F, seed: u64) {
    let (model, pattern, rows) = spec_for(name, fresh).unwrap_or_else(|e| panic!("{e}"));
    let case = EquivCase::new(&model, &pattern, seed).rounded::<F::Scalar>();
    let mut reference = case.reference(&model);
    let mut gen = case
        .load(fresh, &model, &pattern)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut rng = StdRng::seed_from_u64(seed);
    let (mut predicts, mut accepted, mut rejected) = (0, 0, 0);
    let mut worst = Deviation::default();
    for step in 1..=STEPS {
        let inputs: Vec<f64> = (0..model.input_len())
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let what = format!("{name} step {step}");
        if rows.is_empty() || rng.random_bool(0.3) {
            reference
                .predict(case.dt, &inputs)
                .unwrap_or_else(|e| panic!("{what}: reference predict: {e}"));
            view::predict(&mut gen, case.dt, &inputs).unwrap_or_else(|e| panic!("{what}: {e}"));
            predicts += 1;
        } else {
            let k = rng.random_range(0..rows.len());
            let row = rows[k];
            let r = case.r[row.meas][row.row];
            reference.inputs.clone_from(&inputs);
            let h = reference
                .linearize_measurement(row.meas)
                .unwrap_or_else(|e| panic!("{what}: {e}"))
                .value[row.row];
            let y = h + r.sqrt() * normal(&mut rng);
            let want = reference.update_scalar(row.meas, row.row, y, r, case.gate[row.meas]);
            let got =
                view::update_row(&mut gen, k, y, &inputs).unwrap_or_else(|e| panic!("{what}: {e}"));
            let row_name = fresh.row_name(k).unwrap_or_default();
            match (&want, &got) {
                (Ok(w), Ok((nu, s))) => {
                    let scale = y.abs().max(w.s.sqrt());
                    assert!(
                        (nu - w.nu).abs() <= TOL.0 * scale && (s - w.s).abs() <= TOL.0 * w.s,
                        "{what} {row_name}: innovation ({nu:e}, {s:e}), want ({:e}, {:e})",
                        w.nu,
                        w.s
                    );
                    accepted += 1;
                }
                (Err(w), Err(g)) => {
                    assert_eq!(
                        reject_of_reference(w),
                        Some(*g),
                        "{what} {row_name}: rejections differ"
                    );
                    rejected += 1;
                }
                _ => panic!("{what} {row_name}: reference {want:?}, generated {got:?}"),
            }
        }
        if step % CHECKPOINT_EVERY == 0 || step == STEPS {
            let (x, p) = (view::x_f64(&gen), view::p_f64(&gen));
            let d = state_deviation(&x, &reference.x, &[&reference.x], &[&reference.p])
                .max(cov_deviation(&p, &reference.p, &[&reference.p], &pattern));
            assert!(
                d.within(TOL),
                "{what}: relative error {:e} at {}",
                d.max_rel,
                d.at
            );
            assert!(
                pattern.leaks(&reference.p).is_empty(),
                "{what}: the reference's P leaks out of the generated pattern"
            );
            worst = worst.max(d);
        }
    }
    eprintln!(
        "{name}: {predicts} predicts, {accepted} accepted, {rejected} rejected updates; \
         worst relative error {:e} at {}",
        worst.max_rel, worst.at
    );
    // A sequence that never fused anything would prove little.
    assert!(
        rows.is_empty() || accepted > STEPS / 2,
        "{name}: {accepted} accepted"
    );
}

macro_rules! sequence_tests {
    ($name:ident) => {
        #[test]
        fn $name() {
            let fresh = generated::f64::$name::Filter::new();
            run_sequence(stringify!($name), &fresh, 20_260_101);
        }
    };
}

generated::for_each_filter!(sequence_tests);
