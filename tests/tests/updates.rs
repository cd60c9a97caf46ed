//! Measurement updates: sequential scalar updates equal the batch update for linear
//! measurements, Joseph equals plain for the optimal gain, and every rejection path leaves
//! the filter bit-identical.

mod common;

use common::*;
use estimator_spec::model::Estimator;
use estimator_tests::{ReferenceEkf, Reject, UpdateForm};
use nalgebra::{DMatrix, DVector};

/// No renormalisation: renormalising after every scalar update is not the same as once
/// after the batch, and the identity under test is the linear one.
fn without_renormalisation(mut m: Estimator) -> Estimator {
    for b in &mut m.states {
        b.renormalize = false;
    }
    m
}

/// A measured value near the prediction, so the update does something sizeable.
fn measured(ekf: &ReferenceEkf, meas: usize, seed: u64) -> Vec<f64> {
    let h = ekf.linearize_measurement(meas).expect("evaluates").value;
    h.iter()
        .enumerate()
        .map(|(i, v)| v + 0.1 * ((seed as f64 + 1.0) * (i as f64 + 1.0)).sin())
        .collect()
}

#[test]
fn sequential_scalar_updates_equal_the_batch_update_for_linear_measurements() {
    let m = without_renormalisation(tracking());
    // Linear in the state: h = S_g w + b_g, h = r, h = v.
    for name in ["gyro", "gps_pos", "gps_vel"] {
        let k = meas_index(&m, name);
        for form in [UpdateForm::Joseph, UpdateForm::Plain] {
            for seed in SEEDS {
                let mut seq = ReferenceEkf::random(m.clone(), seed);
                seq.form = form;
                let mut batch = seq.clone();
                let ys = measured(&seq, k, seed);
                let var = m.measurements[k].variance.clone();
                for (row, (&y, &r)) in ys.iter().zip(&var).enumerate() {
                    seq.update_scalar(k, row, y, r, None).expect("accepted");
                }
                let r = DMatrix::from_diagonal(&DVector::from_vec(var));
                batch.update_vector(k, &ys, &r).expect("accepted");
                // Exact identity; differences are rounding of a few 19x19 products.
                let scale = max_abs(&batch.p);
                let dp = max_diff(&seq.p, &batch.p);
                let dx = (&seq.x - &batch.x).amax();
                assert!(
                    dp <= 1e-12 * scale,
                    "{name} {form:?} seed {seed}: |dP| = {dp:e}"
                );
                assert!(
                    dx <= 1e-12 * batch.x.amax().max(1.0),
                    "{name} {form:?} seed {seed}: |dx| = {dx:e}"
                );
            }
        }
    }
}

#[test]
fn joseph_equals_plain_for_the_optimal_gain() {
    let m = tracking();
    for seed in SEEDS {
        for (k, meas) in m.measurements.iter().enumerate() {
            let base = ReferenceEkf::random(m.clone(), seed);
            let ys = measured(&base, k, seed);
            for (row, &y) in ys.iter().enumerate() {
                let mut joseph = base.clone();
                let mut plain = base.clone();
                plain.form = UpdateForm::Plain;
                let r = meas.variance[row];
                let a = joseph.update_scalar(k, row, y, r, None).expect("accepted");
                let b = plain.update_scalar(k, row, y, r, None).expect("accepted");
                assert_eq!(a, b);
                assert_eq!(bits(&joseph.x), bits(&plain.x), "same gain, same state");
                // (I-KH)P(I-KH)ᵀ + rKKᵀ - (P - KHP) = K(HPHᵀ + r)Kᵀ - PHᵀKᵀ = 0 for K = PHᵀ/s:
                // only rounding remains, relative to the size of P.
                let d = max_diff(&joseph.p, &plain.p);
                assert!(
                    d <= 1e-12 * max_abs(&base.p),
                    "{} row {row} seed {seed}: {d:e}",
                    meas.name
                );
            }
        }
    }
}

#[test]
fn accepted_update_reports_the_prior_innovation_and_keeps_q_unit() {
    let m = tracking();
    let k = meas_index(&m, "accel");
    let mut ekf = ReferenceEkf::random(m.clone(), 7);
    let lin = ekf.linearize_measurement(k).expect("evaluates");
    let h = lin.jacobian.rows(0, 1).into_owned();
    let s = (&h * &ekf.p * h.transpose())[(0, 0)] + 0.01;
    let inn = ekf
        .update_scalar(k, 0, lin.value[0] + 0.3, 0.01, None)
        .expect("accepted");
    assert!((inn.nu - 0.3).abs() < 1e-15);
    assert!((inn.s - s).abs() <= 1e-14 * s);
    let q = state_offset(&m, "q");
    assert!((ekf.x.rows(q, 4).norm() - 1.0).abs() < 1e-15);
}

/// Runs `f` on a random filter and checks it is rejected with `want`, x and P untouched.
fn assert_rejected(
    what: &str,
    form: UpdateForm,
    want: fn(&Reject) -> bool,
    f: impl Fn(&mut ReferenceEkf) -> Result<(), Reject>,
) {
    let m = tracking();
    for seed in SEEDS {
        let mut ekf = ReferenceEkf::random(m.clone(), seed);
        ekf.form = form;
        let (x0, p0) = (bits(&ekf.x), bits(&ekf.p));
        match f(&mut ekf) {
            Err(e) => assert!(want(&e), "{what} seed {seed}: wrong rejection {e:?}"),
            Ok(()) => panic!("{what} seed {seed}: accepted"),
        }
        assert_eq!(bits(&ekf.x), x0, "{what} seed {seed}: x changed");
        assert_eq!(bits(&ekf.p), p0, "{what} seed {seed}: P changed");
    }
}

fn prior_s(ekf: &ReferenceEkf, k: usize, row: usize) -> (f64, f64) {
    let lin = ekf.linearize_measurement(k).expect("evaluates");
    let h = lin.jacobian.rows(row, 1).into_owned();
    (lin.value[row], (&h * &ekf.p * h.transpose())[(0, 0)])
}

#[test]
fn rejections_leave_the_filter_bit_identical() {
    let mag = meas_index(&tracking(), "mag");
    let not_finite: fn(&Reject) -> bool = |e| *e == Reject::NotFinite;
    let bad_s: fn(&Reject) -> bool = |e| *e == Reject::BadInnovationVariance;
    let gated: fn(&Reject) -> bool = |e| matches!(e, Reject::Gated { .. });
    let scalar = |y: f64, r: f64, gate| {
        move |e: &mut ReferenceEkf| e.update_scalar(mag, 1, y, r, gate).map(|_| ())
    };
    for form in [UpdateForm::Joseph, UpdateForm::Plain] {
        assert_rejected("NaN y", form, not_finite, scalar(f64::NAN, 1e-3, None));
        assert_rejected(
            "+inf y",
            form,
            not_finite,
            scalar(f64::INFINITY, 1e-3, None),
        );
        assert_rejected(
            "-inf y",
            form,
            not_finite,
            scalar(f64::NEG_INFINITY, 1e-3, Some(9.0)),
        );
        assert_rejected("NaN r", form, bad_s, scalar(0.0, f64::NAN, None));
        assert_rejected("s < 0", form, bad_s, |e| {
            let (_, hph) = prior_s(e, mag, 1);
            e.update_scalar(mag, 1, 0.0, -hph - 1.0, None).map(|_| ())
        });
        assert_rejected("gate", form, gated, |e| {
            let (h, hph) = prior_s(e, mag, 1);
            let s = hph + 1e-3;
            // ν = 3.01 √s, ν² ≈ 9.06 s > 9 s.
            e.update_scalar(mag, 1, h + 3.01 * s.sqrt(), 1e-3, Some(9.0))
                .map(|_| ())
        });
        assert_rejected("vector NaN", form, not_finite, |e| {
            e.update_vector(mag, &[0.0, f64::NAN, 0.0], &DMatrix::identity(3, 3))
                .map(|_| ())
        });
        assert_rejected("vector S not PD", form, bad_s, |e| {
            e.update_vector(mag, &[0.0; 3], &(DMatrix::identity(3, 3) * -1e6))
                .map(|_| ())
        });
    }
}

#[test]
fn zero_innovation_variance_is_rejected() {
    let m = tracking();
    let mag = meas_index(&m, "mag");
    for form in [UpdateForm::Joseph, UpdateForm::Plain] {
        let mut ekf = ReferenceEkf::random(m.clone(), 5);
        ekf.form = form;
        ekf.p.fill(0.0);
        let (x0, p0) = (bits(&ekf.x), bits(&ekf.p));
        // s = H·0·Hᵀ + 0 = 0 exactly.
        assert_eq!(
            ekf.update_scalar(mag, 1, 0.0, 0.0, None),
            Err(Reject::BadInnovationVariance)
        );
        assert_eq!((bits(&ekf.x), bits(&ekf.p)), (x0, p0));
    }
}

#[test]
fn gate_accepts_innovations_inside_it() {
    let m = tracking();
    let mag = meas_index(&m, "mag");
    for seed in SEEDS {
        let mut ekf = ReferenceEkf::random(m.clone(), seed);
        let (h, hph) = prior_s(&ekf, mag, 1);
        let s = hph + 1e-3;
        // ν = 2.99 √s: ν² ≈ 8.94 s ≤ 9 s.
        let inn = ekf.update_scalar(mag, 1, h + 2.99 * s.sqrt(), 1e-3, Some(9.0));
        assert!(inn.is_ok(), "seed {seed}: {inn:?}");
    }
}
