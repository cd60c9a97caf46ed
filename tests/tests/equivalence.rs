//! The generated code against the dense reference EKF, function by function, for every
//! spec (`generated::for_each_filter!`) in f64 and f32: `predict` and every measurement
//! row, each over [`CASES`] random configurations (unit quaternions, SPD covariances on
//! the generated pattern, parameters, noises, gates, period and inputs; measurements near
//! `h(x)` so that every update is accepted).
//!
//! The reference runs in f64 from exactly the values the generated filter holds (the case
//! rounded to its scalar), so the f32 bound measures the f32 arithmetic alone. The error
//! measure is described in `estimator_tests::harness::compare`.

use estimator_spec::model::Estimator;
use estimator_tests::harness::cases::{measurement, spec_for};
use estimator_tests::harness::compare::{filter_deviation, state_deviation};
use estimator_tests::harness::{CovPattern, Deviation, EquivCase, GeneratedFilter, Tolerance};
use rand::rngs::StdRng;
use rand::SeedableRng;

mod adapters {
    use estimator_tests::generated_adapter;
    generated::for_each_filter!(generated_adapter);
}

/// Random configurations per generated function.
const CASES: u64 = 200;

/// f64: the two sides differ only in evaluation order (CSE, factored products), a few
/// hundred roundings of 1.1e-16 at most per entry, relative to the entry's scale.
const TOL_F64: Tolerance = Tolerance(1e-9);
/// f32: the same evaluation-order argument with a unit roundoff of 6e-8.
const TOL_F32: Tolerance = Tolerance(1e-4);

/// The reference's P must keep every structurally zero entry exactly zero: the generated
/// code does not store them, so a leak would be an error of the structure analysis.
fn assert_no_leak(pattern: &CovPattern, p: &nalgebra::DMatrix<f64>, what: &str) {
    let leaks = pattern.leaks(p);
    assert!(
        leaks.is_empty(),
        "{what}: the reference's P is non-zero at entries the generated code does not store \
         (row, col, value): {:?}",
        &leaks[..leaks.len().min(8)]
    );
}

fn check_predict<G: GeneratedFilter>(name: &str, tol: Tolerance) {
    let (model, pattern, _) = spec_for::<G>(name).unwrap_or_else(|e| panic!("{e}"));
    let mut worst = Deviation::default();
    for seed in 0..CASES {
        let case = EquivCase::new(&model, &pattern, seed).rounded::<G>();
        let mut reference = case.reference(&model);
        let mut gen: G = case
            .generated(&model, &pattern)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        reference
            .predict(case.dt, &case.inputs)
            .unwrap_or_else(|e| panic!("{name} seed {seed}: reference predict: {e}"));
        gen.predict(case.dt, &case.inputs)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let what = format!("{name} {} predict seed {seed}", G::PRECISION);
        assert_no_leak(&pattern, &reference.p, &what);
        let d = filter_deviation(&gen, &reference, &case, &pattern);
        d.assert_within(tol, &what);
        worst = worst.max(d);
    }
    eprintln!(
        "{name} {} predict: worst relative error {:e} at {}",
        G::PRECISION,
        worst.max_rel,
        worst.at
    );
}

fn check_rows<G: GeneratedFilter>(name: &str, tol: Tolerance) {
    let (model, pattern, rows) = spec_for::<G>(name).unwrap_or_else(|e| panic!("{e}"));
    for (k, row) in rows.iter().enumerate() {
        let row_name = G::row_names()[k];
        let mut worst = Deviation::default();
        for seed in 0..CASES {
            let case_seed = 1_000_000 + 1000 * k as u64 + seed;
            let case = EquivCase::new(&model, &pattern, case_seed).rounded::<G>();
            let mut reference = case.reference(&model);
            let mut gen: G = case
                .generated(&model, &pattern)
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            let r = case.r[row.meas][row.row];
            let mut rng = StdRng::seed_from_u64(case_seed);
            let y = G::round(
                measurement(&reference, *row, r, &mut rng).unwrap_or_else(|e| panic!("{e}")),
            );
            let what = format!("{name} {} {row_name} seed {case_seed}", G::PRECISION);
            let want = reference
                .update_scalar(row.meas, row.row, y, r, case.gate[row.meas])
                .unwrap_or_else(|e| panic!("{what}: the reference rejects: {e}"));
            let got = gen
                .update(k, y, &case.inputs)
                .unwrap_or_else(|e| panic!("{what}: {e}"))
                .unwrap_or_else(|e| panic!("{what}: the generated code rejects: {e:?}"));
            assert_no_leak(&pattern, &reference.p, &what);
            // ν = y − h: its operands are of the size of y; s is a sum of positive terms.
            let (nu_scale, s_scale) = (y.abs().max(want.s.sqrt()), want.s);
            let mut d = Deviation::default();
            d = d.max(state_deviation(
                &[got.0, got.1],
                &nalgebra::DVector::from_vec(vec![want.nu, want.s]),
                &[&nalgebra::DVector::from_vec(vec![nu_scale, s_scale])],
                &[],
            ));
            assert!(d.within(tol), "{what}: innovation (ν, s) off: {}", d.at);
            let d = filter_deviation(&gen, &reference, &case, &pattern);
            d.assert_within(tol, &what);
            worst = worst.max(d);
        }
        eprintln!(
            "{name} {} {row_name}: worst relative error {:e} at {}",
            G::PRECISION,
            worst.max_rel,
            worst.at
        );
    }
}

/// The loaded configuration is exactly the case: the adapters and the parameter layout
/// put every value where the reference has it.
fn check_loading<G: GeneratedFilter>(name: &str) {
    let (model, pattern, _) = spec_for::<G>(name).unwrap_or_else(|e| panic!("{e}"));
    let case = EquivCase::new(&model, &pattern, 99).rounded::<G>();
    let gen: G = case
        .generated(&model, &pattern)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(gen.x(), case.x.as_slice());
    assert_eq!(pattern.unpack(&gen.p()), case.p);
    assert_eq!(gen.model_params(), case.params);
    for (block, q) in model.states.iter().zip(&case.q) {
        if let Some(q) = q {
            let field = format!("q_{}", block.name);
            assert_eq!(gen.param_field(&field).as_ref(), Ok(q), "{field}");
        }
    }
    for (m, r) in model.measurements.iter().zip(&case.r) {
        let field = format!("r_{}", m.name);
        assert_eq!(gen.param_field(&field).as_ref(), Ok(r), "{field}");
    }
    // The defaults of a fresh filter are the spec's.
    let fresh = G::new();
    assert_eq!(fresh.x(), Estimator::initial_state(&model));
    for m in &model.measurements {
        let gate = fresh.param_field(&format!("gate_{}", m.name));
        assert_eq!(gate, Ok(vec![G::round(m.gate.unwrap_or(f64::INFINITY))]));
        let r = fresh.param_field(&format!("r_{}", m.name));
        let want: Vec<f64> = m.variance.iter().map(|&v| G::round(v)).collect();
        assert_eq!(r, Ok(want), "r_{}", m.name);
    }
}

macro_rules! equivalence_tests {
    ($name:ident) => {
        mod $name {
            use super::*;
            type F64 = super::adapters::$name::F64;
            type F32 = super::adapters::$name::F32;
            const NAME: &str = stringify!($name);

            #[test]
            fn loading_is_exact() {
                check_loading::<F64>(NAME);
                check_loading::<F32>(NAME);
            }
            #[test]
            fn predict_f64() {
                check_predict::<F64>(NAME, TOL_F64);
            }
            #[test]
            fn predict_f32() {
                check_predict::<F32>(NAME, TOL_F32);
            }
            #[test]
            fn rows_f64() {
                check_rows::<F64>(NAME, TOL_F64);
            }
            #[test]
            fn rows_f32() {
                check_rows::<F32>(NAME, TOL_F32);
            }
        }
    };
}

generated::for_each_filter!(equivalence_tests);
