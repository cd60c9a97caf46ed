//! The generated code against the dense reference EKF, function by function, for every
//! spec (`generated::for_each_filter!`) in f64 and f32: `predict` and every measurement
//! row, each over [`CASES`] random configurations (unit quaternions, SPD covariances on
//! the generated pattern, parameters, noises, gates, period and inputs; measurements near
//! `h(x)` so that every update is accepted).
//!
//! The reference runs in f64 from exactly the values the generated filter holds (the case
//! rounded to its scalar), so the f32 bound measures the f32 arithmetic alone. The error
//! measure is described in `estimator_tests::harness::compare`.

use estimator_core::Filter;
use estimator_spec::model::Estimator;
use estimator_tests::harness::cases::{measurement, spec_for};
use estimator_tests::harness::compare::{filter_deviation, state_deviation};
use estimator_tests::harness::view::{self, precision, round};
use estimator_tests::harness::{CovPattern, Deviation, EquivCase, Tolerance};
use rand::rngs::StdRng;
use rand::SeedableRng;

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

fn check_predict<F: Filter + Clone>(name: &str, fresh: &F, tol: Tolerance) {
    let (model, pattern, _) = spec_for(name, fresh).unwrap_or_else(|e| panic!("{e}"));
    let mut worst = Deviation::default();
    for seed in 0..CASES {
        let case = EquivCase::new(&model, &pattern, seed).rounded::<F::Scalar>();
        let mut reference = case.reference(&model);
        let mut gen = case
            .load(fresh, &model, &pattern)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        reference
            .predict(case.dt, &case.inputs)
            .unwrap_or_else(|e| panic!("{name} seed {seed}: reference predict: {e}"));
        view::predict(&mut gen, case.dt, &case.inputs).unwrap_or_else(|e| panic!("{name}: {e}"));
        let what = format!("{name} {} predict seed {seed}", precision(fresh));
        assert_no_leak(&pattern, &reference.p, &what);
        let d = filter_deviation(&gen, &reference, &case, &pattern);
        d.assert_within(tol, &what);
        worst = worst.max(d);
    }
    eprintln!(
        "{name} {} predict: worst relative error {:e} at {}",
        precision(fresh),
        worst.max_rel,
        worst.at
    );
}

fn check_rows<F: Filter + Clone>(name: &str, fresh: &F, tol: Tolerance) {
    let (model, pattern, rows) = spec_for(name, fresh).unwrap_or_else(|e| panic!("{e}"));
    for (k, row) in rows.iter().enumerate() {
        let row_name = fresh.row_name(k).unwrap_or_default();
        let mut worst = Deviation::default();
        for seed in 0..CASES {
            let case_seed = 1_000_000 + 1000 * k as u64 + seed;
            let case = EquivCase::new(&model, &pattern, case_seed).rounded::<F::Scalar>();
            let mut reference = case.reference(&model);
            let mut gen = case
                .load(fresh, &model, &pattern)
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            let r = case.r[row.meas][row.row];
            let mut rng = StdRng::seed_from_u64(case_seed);
            let y = round::<F::Scalar>(
                measurement(&reference, *row, r, &mut rng).unwrap_or_else(|e| panic!("{e}")),
            );
            let what = format!("{name} {} {row_name} seed {case_seed}", precision(fresh));
            let want = reference
                .update_scalar(row.meas, row.row, y, r, case.gate[row.meas])
                .unwrap_or_else(|e| panic!("{what}: the reference rejects: {e}"));
            let got = view::update_row(&mut gen, k, y, &case.inputs)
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
            precision(fresh),
            worst.max_rel,
            worst.at
        );
    }
}

/// The loaded configuration is exactly the case: the harness and the parameter layout
/// put every value where the reference has it.
fn check_loading<F: Filter + Clone>(name: &str, fresh: &F) {
    let (model, pattern, _) = spec_for(name, fresh).unwrap_or_else(|e| panic!("{e}"));
    let round = round::<F::Scalar>;
    let case = EquivCase::new(&model, &pattern, 99).rounded::<F::Scalar>();
    let gen = case
        .load(fresh, &model, &pattern)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(view::x_f64(&gen), case.x.as_slice());
    assert_eq!(pattern.unpack(&view::p_f64(&gen)), case.p);
    assert_eq!(view::model_params(&gen, &model), Ok(case.params.clone()));
    for (block, q) in model.states.iter().zip(&case.q) {
        if let Some(q) = q {
            let field = format!("q_{}", block.name);
            assert_eq!(view::param_f64(&gen, &field).as_ref(), Ok(q), "{field}");
        }
    }
    for (m, r) in model.measurements.iter().zip(&case.r) {
        let field = format!("r_{}", m.name);
        assert_eq!(view::param_f64(&gen, &field).as_ref(), Ok(r), "{field}");
    }
    // The defaults of a fresh filter are the spec's.
    assert_eq!(view::x_f64(fresh), Estimator::initial_state(&model));
    for m in &model.measurements {
        let gate = view::param_f64(fresh, &format!("gate_{}", m.name));
        assert_eq!(gate, Ok(vec![round(m.gate.unwrap_or(f64::INFINITY))]));
        let r = view::param_f64(fresh, &format!("r_{}", m.name));
        let want: Vec<f64> = m.variance.iter().map(|&v| round(v)).collect();
        assert_eq!(r, Ok(want), "r_{}", m.name);
    }
}

macro_rules! equivalence_tests {
    ($name:ident) => {
        mod $name {
            use super::*;
            use generated::{f32::$name::Filter as F32, f64::$name::Filter as F64};
            const NAME: &str = stringify!($name);

            #[test]
            fn loading_is_exact() {
                check_loading(NAME, &F64::new());
                check_loading(NAME, &F32::new());
            }
            #[test]
            fn predict_f64() {
                check_predict(NAME, &F64::new(), TOL_F64);
            }
            #[test]
            fn predict_f32() {
                check_predict(NAME, &F32::new(), TOL_F32);
            }
            #[test]
            fn rows_f64() {
                check_rows(NAME, &F64::new(), TOL_F64);
            }
            #[test]
            fn rows_f32() {
                check_rows(NAME, &F32::new(), TOL_F32);
            }
        }
    };
}

generated::for_each_filter!(equivalence_tests);
