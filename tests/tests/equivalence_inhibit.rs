//! State inhibition and row masks of every generated filter, against the reference EKF
//! run with the same inhibition (gain of the frozen states forced to zero, covariance
//! updated in Joseph form with that gain).
//!
//! With gain `K' = m∘u/s` (m = 0 on frozen states) the Joseph update is
//! `P_ab − (u_a u_b / s)(m_a + m_b − m_a m_b)`: only the frozen × frozen block keeps its
//! value. The generated code takes this path through its shared masked correction; the
//! reference computes `(I − K'H) P (I − K'H)ᵀ + K' r K'ᵀ` densely. They must agree, the
//! frozen states and the frozen × frozen block must not move at all, and the covariance
//! must stay symmetric and positive semi-definite over a long inhibited run (PX4's
//! inhibition path once broke exactly this).

use estimator_core::{Filter, Reject};
use estimator_tests::harness::cases::{frozen_states, measurement, spec_for};
use estimator_tests::harness::compare::{cov_deviation, filter_deviation};
use estimator_tests::harness::view::{self, precision, round, unit_roundoff};
use estimator_tests::harness::{EquivCase, Tolerance};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// Random configurations per row.
const CASES: u64 = 40;
/// Same argument as the plain equivalence bounds: evaluation order only.
const TOL_F64: Tolerance = Tolerance(1e-9);
const TOL_F32: Tolerance = Tolerance(1e-4);

fn check_inhibited_rows<F: Filter + Clone>(name: &str, fresh: &F, tol: Tolerance) {
    let (model, pattern, rows) = spec_for(name, fresh).unwrap_or_else(|e| panic!("{e}"));
    let epsilon = unit_roundoff::<F::Scalar>();
    for (k, row) in rows.iter().enumerate() {
        for seed in 0..CASES {
            let case_seed = 7_000_000 + 1000 * k as u64 + seed;
            let case = EquivCase::new(&model, &pattern, case_seed).rounded::<F::Scalar>();
            let mut rng = StdRng::seed_from_u64(case_seed);
            let frozen = frozen_states(&model, &mut rng);
            let mut reference = case.reference(&model);
            reference.inhibit = (0..model.state_len())
                .map(|i| frozen.contains(&i))
                .collect();
            let mut gen = case
                .load(fresh, &model, &pattern)
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            view::set_inhibited_states(&mut gen, &frozen);
            let r = case.r[row.meas][row.row];
            let y = round::<F::Scalar>(
                measurement(&reference, *row, r, &mut rng).unwrap_or_else(|e| panic!("{e}")),
            );
            let what = format!(
                "{name} {} {} seed {case_seed} frozen {frozen:?}",
                precision(fresh),
                fresh.row_name(k).unwrap_or_default()
            );
            let (x0, p0) = (view::x_f64(&gen), view::p_f64(&gen));
            reference
                .update_scalar(row.meas, row.row, y, r, case.gate[row.meas])
                .unwrap_or_else(|e| panic!("{what}: the reference rejects: {e}"));
            view::update_row(&mut gen, k, y, &case.inputs)
                .unwrap_or_else(|e| panic!("{what}: {e}"))
                .unwrap_or_else(|e| panic!("{what}: the generated code rejects: {e:?}"));
            let d = filter_deviation(&gen, &reference, &case, &pattern);
            d.assert_within(tol, &what);
            // Frozen states do not move. A quaternion block is renormalised after the
            // update: wholly frozen, that moves it by rounding only; partly frozen, its
            // frozen elements are rescaled with the others (the reference does the same,
            // checked above), so only the wholly frozen blocks are held here.
            let (x1, p1) = (view::x_f64(&gen), view::p_f64(&gen));
            for &i in &frozen {
                let quat = model
                    .states
                    .iter()
                    .find(|b| b.renormalize && b.offset <= i && i < b.offset + b.len());
                match quat {
                    Some(b) if (b.offset..b.offset + b.len()).all(|j| frozen.contains(&j)) => {
                        assert!(
                            (x1[i] - x0[i]).abs() <= 8.0 * epsilon,
                            "{what}: frozen x[{i}] moved"
                        );
                    }
                    Some(_) => {}
                    None => assert_eq!(x1[i], x0[i], "{what}: frozen x[{i}] moved"),
                }
            }
            // An error-state quaternion whose δθ is partly frozen: the reset `G P Gᵀ` turns
            // the error's axes by the free components' correction, which moves the frozen
            // entries of its rows (as in the reference, checked above); held only where
            // neither index is such a δθ.
            let turned = |i: usize| {
                model.states.iter().any(|b| {
                    let theta = b.offset + 1..b.offset + 4;
                    b.error_state
                        && theta.contains(&i)
                        && theta.clone().any(|j| !frozen.contains(&j))
                })
            };
            for (slot, (&a, &b)) in pattern.row.iter().zip(&pattern.col).enumerate() {
                if frozen.contains(&a) && frozen.contains(&b) && !turned(a) && !turned(b) {
                    assert_eq!(p1[slot], p0[slot], "{what}: frozen block P[{a},{b}] moved");
                }
            }
        }
    }
}

/// A long run of predicts and inhibited updates: the generated covariance stays equal to
/// the reference's, symmetric (it is stored once) and positive semi-definite.
fn check_inhibited_sequence<F: Filter + Clone>(name: &str, fresh: &F) {
    let (model, pattern, rows) = spec_for(name, fresh).unwrap_or_else(|e| panic!("{e}"));
    let case = EquivCase::new(&model, &pattern, 4242).rounded::<F::Scalar>();
    let mut rng = StdRng::seed_from_u64(4242);
    let frozen = frozen_states(&model, &mut rng);
    let mut reference = case.reference(&model);
    reference.inhibit = (0..model.state_len())
        .map(|i| frozen.contains(&i))
        .collect();
    let mut gen = case
        .load(fresh, &model, &pattern)
        .unwrap_or_else(|e| panic!("{e}"));
    view::set_inhibited_states(&mut gen, &frozen);
    for step in 0..400 {
        if step % 4 == 0 {
            reference
                .predict(case.dt, &case.inputs)
                .unwrap_or_else(|e| panic!("{e}"));
            view::predict(&mut gen, case.dt, &case.inputs).unwrap_or_else(|e| panic!("{e}"));
        }
        let k = rng.random_range(0..rows.len());
        let row = rows[k];
        let r = case.r[row.meas][row.row];
        let y = measurement(&reference, row, r, &mut rng).unwrap_or_else(|e| panic!("{e}"));
        let want = reference
            .update_scalar(row.meas, row.row, y, r, None)
            .is_ok();
        let got = view::update_row(&mut gen, k, y, &case.inputs)
            .unwrap_or_else(|e| panic!("{e}"))
            .is_ok();
        assert_eq!(want, got, "{name} step {step}: verdicts differ");
    }
    let what = format!(
        "{name} {} inhibited sequence, frozen {frozen:?}",
        precision(fresh)
    );
    let p_gen = view::p_f64(&gen);
    let d = cov_deviation(&p_gen, &reference.p, &[&case.p, &reference.p], &pattern);
    assert!(
        d.within(Tolerance(1e-8)),
        "{what}: relative error {:e} at {}",
        d.max_rel,
        d.at
    );
    let asym = (&reference.p - reference.p.transpose()).abs().max();
    assert!(
        asym <= 1e-12 * reference.p.abs().max(),
        "{what}: reference P asymmetric by {asym:e}"
    );
    let p = pattern.unpack(&p_gen);
    let eig = p.symmetric_eigen();
    let min = eig.eigenvalues.min();
    assert!(
        min >= -1e-9 * eig.eigenvalues.max(),
        "{what}: P not PSD, min eigenvalue {min:e}"
    );
}

/// A switched-off row is rejected as `Disabled` by the run-time dispatch and leaves the
/// filter bit-identical; switched back on, the same measurement is fused.
fn check_row_mask<F: Filter + Clone>(name: &str, fresh: &F) {
    let (model, pattern, rows) = spec_for(name, fresh).unwrap_or_else(|e| panic!("{e}"));
    for (k, row) in rows.iter().enumerate() {
        let case = EquivCase::new(&model, &pattern, 90_000 + k as u64).rounded::<F::Scalar>();
        let reference = case.reference(&model);
        let mut gen = case
            .load(fresh, &model, &pattern)
            .unwrap_or_else(|e| panic!("{e}"));
        let mut rng = StdRng::seed_from_u64(k as u64);
        let r = case.r[row.meas][row.row];
        let y = round::<F::Scalar>(
            measurement(&reference, *row, r, &mut rng).unwrap_or_else(|e| panic!("{e}")),
        );
        view::set_row(&mut gen, k, false).unwrap_or_else(|e| panic!("{e}"));
        let (x0, p0) = (view::x_f64(&gen), view::p_f64(&gen));
        let verdict =
            view::update_row(&mut gen, k, y, &case.inputs).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(verdict, Err(Reject::Disabled), "{name} row {k}");
        assert_eq!(
            (view::x_f64(&gen), view::p_f64(&gen)),
            (x0.clone(), p0.clone()),
            "{name} row {k}: a disabled row moved the filter"
        );
        // Other rows are unaffected by this row's switch.
        view::set_row(&mut gen, k, true).unwrap_or_else(|e| panic!("{e}"));
        let verdict =
            view::update_row(&mut gen, k, y, &case.inputs).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            verdict.is_ok(),
            "{name} row {k}: re-enabled row rejected: {verdict:?}"
        );
        assert_ne!(
            view::p_f64(&gen),
            p0,
            "{name} row {k}: an accepted row left P unchanged"
        );
    }
}

macro_rules! inhibit_tests {
    ($name:ident) => {
        mod $name {
            use super::*;
            use generated::{f32::$name::Filter as F32, f64::$name::Filter as F64};
            const NAME: &str = stringify!($name);

            #[test]
            fn inhibited_rows_f64() {
                check_inhibited_rows(NAME, &F64::new(), TOL_F64);
            }
            #[test]
            fn inhibited_rows_f32() {
                check_inhibited_rows(NAME, &F32::new(), TOL_F32);
            }
            #[test]
            fn inhibited_sequence_stays_symmetric_psd() {
                check_inhibited_sequence(NAME, &F64::new());
            }
            #[test]
            fn row_mask() {
                check_row_mask(NAME, &F64::new());
                check_row_mask(NAME, &F32::new());
            }
        }
    };
}

generated::for_each_filter!(inhibit_tests);
