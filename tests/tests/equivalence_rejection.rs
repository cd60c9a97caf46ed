//! Rejection paths of every row of every generated filter (f64 and f32), against the
//! reference: a NaN or infinite measurement, a non-positive innovation variance (a large
//! negative noise variance), and a gate failure (γ = 4, ν = 10·√s). In each case both
//! sides return the same verdict and leave x and P bit-identical.

use estimator_core::{Filter, Reject};
use estimator_tests::harness::cases::spec_for;
use estimator_tests::harness::view::{self, precision, reject_of_reference, round};
use estimator_tests::harness::{EquivCase, RowRef};

/// Random configurations per row and rejection kind.
const CASES: u64 = 20;

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|a| a.to_bits()).collect()
}

/// One rejected update: the expected verdict from both sides, nothing changed.
struct Attempt<'a> {
    what: &'a str,
    row: usize,
    y: f64,
    r: f64,
    gate: Option<f64>,
    expect: Reject,
}

fn check_rejects<F: Filter>(
    reference: &mut estimator_tests::ReferenceEkf,
    gen: &mut F,
    meas_row: RowRef,
    inputs: &[f64],
    a: &Attempt<'_>,
) {
    let (x0, p0) = (bits(reference.x.as_slice()), bits(reference.p.as_slice()));
    let (gx0, gp0) = (bits(&view::x_f64(gen)), bits(&view::p_f64(gen)));
    let want = reference.update_scalar(meas_row.meas, meas_row.row, a.y, a.r, a.gate);
    let got =
        view::update_row(gen, a.row, a.y, inputs).unwrap_or_else(|e| panic!("{}: {e}", a.what));
    match &want {
        Err(w) => assert_eq!(
            reject_of_reference(w),
            Some(a.expect),
            "{}: reference",
            a.what
        ),
        Ok(i) => panic!("{}: the reference accepts ({i:?})", a.what),
    }
    assert_eq!(got, Err(a.expect), "{}: generated", a.what);
    assert_eq!(bits(reference.x.as_slice()), x0, "{}: reference x", a.what);
    assert_eq!(bits(reference.p.as_slice()), p0, "{}: reference P", a.what);
    assert_eq!(
        bits(&view::x_f64(gen)),
        gx0,
        "{}: generated x changed",
        a.what
    );
    assert_eq!(
        bits(&view::p_f64(gen)),
        gp0,
        "{}: generated P changed",
        a.what
    );
}

fn run_rejections<F: Filter + Clone>(name: &str, fresh: &F) {
    let (model, pattern, rows) = spec_for(name, fresh).unwrap_or_else(|e| panic!("{e}"));
    let round = round::<F::Scalar>;
    for (k, row) in rows.iter().enumerate() {
        let row_name = fresh.row_name(k).unwrap_or_default();
        for seed in 0..CASES {
            let case_seed = 5_000_000 + 100 * k as u64 + seed;
            let case = EquivCase::new(&model, &pattern, case_seed).rounded::<F::Scalar>();
            let mut reference = case.reference(&model);
            let mut gen = case
                .load(fresh, &model, &pattern)
                .unwrap_or_else(|e| panic!("{e}"));
            let r = case.r[row.meas][row.row];
            let gate = case.gate[row.meas];
            let h = reference
                .linearize_measurement(row.meas)
                .unwrap_or_else(|e| panic!("{e}"))
                .value[row.row];
            let p = precision(fresh);
            for y in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let what = format!("{name} {p} {row_name} seed {seed}: y = {y}");
                let a = Attempt {
                    what: &what,
                    row: k,
                    y,
                    r,
                    gate,
                    expect: Reject::NonFiniteMeasurement,
                };
                check_rejects(&mut reference, &mut gen, *row, &case.inputs, &a);
            }

            // s = H P Hᵀ + r < 0 for any P of these cases (|H P Hᵀ| ≪ 1e30).
            let r_neg = -1e30;
            let field = format!("r_{}", model.measurements[row.meas].name);
            let mut neg = case.r[row.meas].clone();
            neg[row.row] = r_neg;
            view::set_param(&mut gen, &field, &neg).unwrap_or_else(|e| panic!("{e}"));
            let what = format!("{name} {p} {row_name} seed {seed}: r = {r_neg:e}");
            let a = Attempt {
                what: &what,
                row: k,
                y: round(h),
                r: r_neg,
                gate,
                expect: Reject::NonPositiveVariance,
            };
            check_rejects(&mut reference, &mut gen, *row, &case.inputs, &a);
            view::set_param(&mut gen, &field, &case.r[row.meas]).unwrap_or_else(|e| panic!("{e}"));

            // s from an accepted update on a copy, then ν = 10·√s against γ = 4.
            let s = reference
                .clone()
                .update_scalar(row.meas, row.row, h, r, None)
                .unwrap_or_else(|e| panic!("{name} {row_name}: {e}"))
                .s;
            let gamma = 4.0;
            let field = format!("gate_{}", model.measurements[row.meas].name);
            view::set_param(&mut gen, &field, &[gamma]).unwrap_or_else(|e| panic!("{e}"));
            let what = format!("{name} {p} {row_name} seed {seed}: gated");
            let a = Attempt {
                what: &what,
                row: k,
                y: round(h + 10.0 * s.sqrt()),
                r,
                gate: Some(gamma),
                expect: Reject::Gate,
            };
            check_rejects(&mut reference, &mut gen, *row, &case.inputs, &a);
            // The same gate lets a measurement at h(x) through, on both sides.
            let y = round(h);
            let want = reference.update_scalar(row.meas, row.row, y, r, Some(gamma));
            let got =
                view::update_row(&mut gen, k, y, &case.inputs).unwrap_or_else(|e| panic!("{e}"));
            assert!(
                want.is_ok() && got.is_ok(),
                "{name} {p} {row_name} seed {seed}: ν ≈ 0 under γ = 4: reference {want:?}, \
                 generated {got:?}"
            );
        }
    }
}

macro_rules! rejection_tests {
    ($name:ident) => {
        mod $name {
            use super::*;
            use generated::{f32::$name::Filter as F32, f64::$name::Filter as F64};
            #[test]
            fn rejects_f64() {
                run_rejections(stringify!($name), &F64::new());
            }
            #[test]
            fn rejects_f32() {
                run_rejections(stringify!($name), &F32::new());
            }
        }
    };
}

generated::for_each_filter!(rejection_tests);

/// The health check (`health = true;`): a row whose correction would make a variance
/// negative. The case's P is made indefinite in one 2×2 block — state `a` fully
/// correlated with the measured state `c` (`P_ac = √(P_aa P_cc)`) and then `P_aa` divided
/// by 10⁶ — so that `u_a²/s ≈ P_aa,before · H²P_cc/(H²P_cc + r)` is far above the new
/// `P_aa`: both sides reject it as [`Reject::NegativeVariance`] and leave x and P as they
/// were (bit for bit).
fn health_rejects<F: Filter + Clone>(name: &str, fresh: &F, row_name: &str, a: &str, c: &str) {
    let (model, pattern, rows) = spec_for(name, fresh).unwrap_or_else(|e| panic!("{e}"));
    let k = fresh.row_index(row_name).expect("row");
    let (ia, ic) = (
        fresh.state_index(a).expect("a"),
        fresh.state_index(c).expect("c"),
    );
    for seed in 0..CASES {
        let mut case = EquivCase::new(&model, &pattern, 7_000_000 + seed);
        let pac = (case.p[(ia, ia)] * case.p[(ic, ic)]).sqrt();
        case.p[(ia, ic)] = pac;
        case.p[(ic, ia)] = pac;
        case.p[(ia, ia)] *= 1e-6;
        let case = case.rounded::<F::Scalar>();
        let mut reference = case.reference(&model);
        let mut gen = case
            .load(fresh, &model, &pattern)
            .unwrap_or_else(|e| panic!("{e}"));
        let row = rows[k];
        let h = reference
            .linearize_measurement(row.meas)
            .unwrap_or_else(|e| panic!("{e}"))
            .value[row.row];
        let what = format!("{name} {} {row_name} seed {seed}: health", precision(fresh));
        let attempt = Attempt {
            what: &what,
            row: k,
            y: round::<F::Scalar>(h),
            r: case.r[row.meas][row.row],
            gate: case.gate[row.meas],
            expect: Reject::NegativeVariance,
        };
        check_rejects(&mut reference, &mut gen, row, &case.inputs, &attempt);
    }
}

/// `(spec, row, indefinite state a, measured state c)` for the specs with `health = true;`.
macro_rules! health_tests {
    ($($name:ident: $row:literal, $a:literal, $c:literal;)*) => {$(
        mod $name {
            use super::*;
            use generated::{f32::$name::Filter as F32, f64::$name::Filter as F64};
            #[test]
            fn health_check_rejects_f64() {
                health_rejects(stringify!($name), &F64::new(), $row, $a, $c);
            }
            #[test]
            fn health_check_rejects_f32() {
                health_rejects(stringify!($name), &F32::new(), $row, $a, $c);
            }
        }
    )*};
}

mod health {
    use super::*;
    health_tests! {
        tracking_es: "gps_pos_x", "v_0", "r_0";
        orientation_es: "gyro_x", "q_1", "w_0";
    }
}
