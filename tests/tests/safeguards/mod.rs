//! The generated covariance safeguards (issue 16) of `localisation_guarded` — r, v, a per
//! NED axis, `ceiling` 1e6 on r, `floor` 1e-4 and `ceiling` 1e4 on v, `floor` 1e-3 on a,
//! `prediction_limit` 10 s — exercised on the compiled module (f64 and f32) and the IR
//! interpreter, which must hold the same bits, and on the dense reference
//! (`estimator_tests::safeguard`, written from the definitions), which the f64 module
//! must match to 1e-9 of the largest entry (of 1 when they are smaller). Each case of [`CASES`] is a scenario of
//! predictions (dt = 0.04 s) and GPS fixes from a prepared P, then its own check.

use codegen::interp::Interpreter;
use estimator_core::{Filter, Scalar};
use estimator_tests::ReferenceEkf;
use nalgebra::DMatrix;

const NAME: &str = "localisation_guarded";
const DT: f64 = 0.04;
/// State indices: r_0, v_0, a_0 (x axis).
const R0: usize = 0;
const V0: usize = 3;
const A0: usize = 6;

/// One step of a scenario.
#[derive(Clone, Copy, Debug)]
enum Step {
    /// `P_ij = P_ji = v`.
    Cov(usize, usize, f64),
    /// `x_i = v`.
    State(usize, f64),
    /// `n` predictions of `DT`.
    Predict(usize),
    /// `secs` seconds of 1 Hz GPS position and velocity fixes at the origin, at rest,
    /// predicting at 25 Hz between them.
    Fixes(usize),
    /// One fix of row `row` (its name).
    Fix(&'static str, f64),
}

/// What a scenario leaves: x, the dense P and the reset count.
struct Outcome {
    x: Vec<f64>,
    p: DMatrix<f64>,
    resets: u32,
}

struct Case {
    name: &'static str,
    steps: &'static [Step],
    check: fn(&Outcome),
}

const CASES: &[Case] = &[
    Case {
        name: "a floor raises a variance that fell below it",
        // P_vv = 1e-6, P_aa = 1e-3: one prediction gives P_vv = 1e-6 + dt²·1e-3 =
        // 2.6e-6, below the 1e-4 floor.
        steps: &[
            Step::Cov(V0, V0, 1e-6),
            Step::Cov(A0, A0, 1e-3),
            Step::Predict(1),
        ],
        check: |o| close(o.p[(V0, V0)], 1e-4, "P_vv raised to its floor"),
    },
    Case {
        name: "a ceiling caps a variance, P stays PSD and keeps its correlations",
        // P_rr = 1e8 (10 km σ) correlated 0.9 with v: predicted past the 1e6 ceiling.
        steps: &[
            Step::Cov(R0, R0, 1e8),
            Step::Cov(R0, V0, 9e3),
            Step::Predict(1),
        ],
        check: |o| {
            close(o.p[(R0, R0)], 1e6, "P_rr capped");
            // D P D keeps every correlation: that of the predicted P, r' = r + dt v and
            // v' = v + dt a from P_rr = 1e8, P_rv = 9e3, P_vv = P_aa = 1.
            let (dt, dt2) = (DT, DT * DT);
            let (rr, rv, vv) = (1e8 + 2.0 * dt * 9e3 + dt2, 9e3 + dt, 1.0 + dt2);
            let want = rv / (rr * vv).sqrt();
            let corr = o.p[(R0, V0)] / (o.p[(R0, R0)] * o.p[(V0, V0)]).sqrt();
            close(corr, want, "correlation of r and v");
            psd(o);
        },
    },
    Case {
        name: "the caller is told when the limit passes, and the grown variances reset",
        // 249 predictions are 9.96 s (within the limit), 251 are 10.04 s (past it).
        steps: &[Step::Predict(249)],
        check: |o| {
            assert_eq!(o.resets, 0);
            // P_rr grew from 100 by the velocity's and acceleration's spread.
            assert!(o.p[(R0, R0)] > 100.0);
        },
    },
    Case {
        name: "past 10 s without a fix, r, v and a are reset to their initial variances",
        steps: &[Step::Predict(251)],
        check: |o| {
            assert_eq!(o.resets, 1);
            // r (7,443 after 249 predictions), v (428) and a (11) had grown past 100, 1
            // and 1: reset, their rows and columns zeroed, at the 250th or 251st
            // prediction (the 251st here, in f64 and f32: 250 steps sum to 10 or less).
            assert!(
                o.p[(R0, R0)] <= 100.0016 * (1.0 + 1e-6),
                "P_rr {}",
                o.p[(R0, R0)]
            );
            assert!(
                o.p[(V0, V0)] <= 1.0016 * (1.0 + 1e-6),
                "P_vv {}",
                o.p[(V0, V0)]
            );
            psd(o);
        },
    },
    Case {
        name: "an accepted fix restarts the clock",
        steps: &[
            Step::Predict(200),
            Step::Fix("gps_pos_x", 0.0),
            Step::Predict(200),
        ],
        check: |o| assert_eq!(o.resets, 0),
    },
    Case {
        name: "a 1,000 s gap is told 99 or 100 times and leaves P bounded and PSD",
        steps: &[Step::Predict(25_000)],
        check: |o| {
            // 100 limits of 10 s, each passed at its 250th or 251st prediction as the
            // sum of the steps rounds (measured: 99 in f64 and f32).
            assert!((99..=100).contains(&o.resets), "{} resets", o.resets);
            psd(o);
            // At most 10 s of growth since the last reset: measured up to 7,443 for
            // P_rr in 249 predictions; the unguarded `localisation` ends the same gap
            // at 5.0e13.
            assert!(o.p[(R0, R0)] < 1e4, "P_rr {}", o.p[(R0, R0)]);
        },
    },
    Case {
        name: "after the gap, the filter re-converges on 30 s of fixes",
        // A velocity error of 1 cm/s on each axis: 10 m away after the gap (within the
        // 5σ gate of the reset P), then 30 s of fixes at the origin at rest.
        steps: &[
            Step::State(V0, 0.01),
            Step::State(V0 + 1, 0.01),
            Step::State(V0 + 2, 0.01),
            Step::Predict(25_000),
            Step::Fixes(30),
        ],
        check: |o| {
            psd(o);
            // Measured: |r| 2.6e-3 m, |v| 9.3e-6 m/s (f64 and f32) from 10 m and 1 cm/s;
            // bounds of about 4× and 10× that.
            for i in 0..3 {
                assert!(o.x[R0 + i].abs() < 1e-2, "r_{i} = {}", o.x[R0 + i]);
                assert!(o.x[V0 + i].abs() < 1e-4, "v_{i} = {}", o.x[V0 + i]);
            }
        },
    },
];

/// Within 1e-6 of `want`: the f32 module stores its floors and ceilings rounded to
/// f32 (a relative 6e-8) and P_vv's rounding from the f64 value.
fn close(got: f64, want: f64, what: &str) {
    assert!(
        (got - want).abs() <= 1e-6 * want.abs(),
        "{what}: {got} vs {want}"
    );
}

/// P is PSD: its smallest eigenvalue is not below −1e-6 of its largest (the f32
/// module's rounding of P's entries).
fn psd(o: &Outcome) {
    let eig = o.p.clone().symmetric_eigen().eigenvalues;
    let (lo, hi) = (eig.min(), eig.max());
    assert!(
        lo >= -1e-6 * hi.abs(),
        "smallest eigenvalue {lo}, largest {hi}"
    );
}

/// The largest difference between `got` and `want`, relative to the largest `|want|`
/// (absolute when that is below 1: a state at rest at the origin).
fn deviation(got: &[f64], want: &[f64]) -> f64 {
    let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let worst = got
        .iter()
        .zip(want)
        .fold(0.0f64, |m, (g, w)| m.max((g - w).abs()));
    worst / scale.max(1.0)
}

fn dense<F: Filter + ?Sized>(f: &F) -> DMatrix<f64> {
    let n = f.state().len();
    DMatrix::from_fn(n, n, |i, j| f.covariance_entry(i, j).to_f64())
}

fn outcome<F: Filter + ?Sized>(f: &F) -> Outcome {
    Outcome {
        x: f.state().iter().map(|v| v.to_f64()).collect(),
        p: dense(f),
        resets: f.prediction_resets(),
    }
}

fn run<F: Filter + ?Sized>(f: &mut F, steps: &[Step]) {
    let s = F::Scalar::from_f64;
    for &step in steps {
        match step {
            Step::Cov(i, j, v) => {
                let k = f.covariance_slot(i, j).expect("stored entry");
                f.covariance_mut()[k] = s(v);
            }
            Step::State(i, v) => f.state_mut()[i] = s(v),
            Step::Predict(n) => (0..n).for_each(|_| f.predict(s(DT), &[])),
            Step::Fixes(secs) => {
                for _ in 0..secs {
                    (0..25).for_each(|_| f.predict(s(DT), &[]));
                    for row in 0..f.row_count() {
                        f.update_row(row, s(0.0), &[]).expect("fix accepted");
                    }
                }
            }
            Step::Fix(row, y) => {
                let r = f.row_index(row).expect("row");
                f.update_row(r, s(y), &[]).expect("fix accepted");
            }
        }
    }
}

fn run_reference(steps: &[Step]) -> ReferenceEkf {
    let spec = estimator_tests::harness::cases::spec_named(NAME).expect("spec");
    let mut ekf = ReferenceEkf::new(spec);
    let fix = |ekf: &mut ReferenceEkf, row: usize, y: f64| {
        let (m, k) = (row / 3, row % 3);
        let meas = &ekf.model.measurements[m];
        let (r, gate) = (meas.variance[k], meas.gate);
        ekf.update_scalar(m, k, y, r, gate).expect("fix accepted");
    };
    for &step in steps {
        match step {
            Step::Cov(i, j, v) => (ekf.p[(i, j)], ekf.p[(j, i)]) = (v, v),
            Step::State(i, v) => ekf.x[i] = v,
            Step::Predict(n) => (0..n).for_each(|_| ekf.predict(DT, &[]).expect("predict")),
            Step::Fixes(secs) => {
                for _ in 0..secs {
                    (0..25).for_each(|_| ekf.predict(DT, &[]).expect("predict"));
                    (0..6).for_each(|row| fix(&mut ekf, row, 0.0));
                }
            }
            // gps_pos_x is row 0 (the only row a scenario fixes by name).
            Step::Fix(_, y) => fix(&mut ekf, 0, y),
        }
    }
    ekf
}

fn interpreter<S: Scalar>() -> Interpreter<S> {
    super::interpreter(NAME)
}

/// Every case on the f64 and f32 modules and interpreters (same bits), its check on
/// each, and the f64 module against the reference: 1e-9 of the largest entry, the
/// tolerance of the equivalence tests.
#[test]
fn safeguards_on_generated_code_interpreter_and_reference() {
    use generated::{f32::localisation_guarded as m32, f64::localisation_guarded as m64};
    for case in CASES {
        let what = case.name;
        let (mut a, mut b) = (m64::Filter::new(), interpreter::<f64>());
        run(&mut a, case.steps);
        run(&mut b, case.steps);
        estimator_tests::harness::lockstep::same(&a, &b, what);
        (case.check)(&outcome(&a));
        let (mut c, mut d) = (m32::Filter::new(), interpreter::<f32>());
        run(&mut c, case.steps);
        run(&mut d, case.steps);
        estimator_tests::harness::lockstep::same(&c, &d, what);
        (case.check)(&outcome(&c));
        let reference = run_reference(case.steps);
        assert_eq!(reference.resets, a.prediction_resets(), "{what}: resets");
        let got = outcome(&a);
        let dx = deviation(&got.x, reference.x.as_slice());
        let dp = deviation(got.p.as_slice(), reference.p.as_slice());
        assert!(
            dx <= 1e-9 && dp <= 1e-9,
            "{what}: x {dx:e}, P {dp:e} from the reference"
        );
    }
}
