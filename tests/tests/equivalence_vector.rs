//! The generated vector updates (`update_gyro`, …, reached through `update_measurement`)
//! against the reference fusing the same rows one scalar update after the other, for
//! every spec and every measurement with several rows, in f64 and f32.
//!
//! Where the rows share their `u` support the generated code fuses them (each row's gain
//! against P less the earlier rows' pending corrections, P corrected once at the end), so
//! this is the test of that algebra: same verdicts row by row, same state, same P. Rows
//! that correct an error-state quaternion reset P once, after the last row, by the sum of
//! their δθ (`ReferenceEkf::with_deferred_reset`), fused or not. The
//! cases cover a row rejected in the middle of the vector (a non-finite value, a gate
//! failure) and a row switched off, which the later rows must not see; and every other
//! case with states inhibited (frozen in the reference too), where the vector update
//! corrects row by row through the shared masked correction.

use estimator_core::{Filter, Reject};
use estimator_tests::harness::cases::{frozen_states, measurement, spec_for};
use estimator_tests::harness::compare::filter_deviation;
use estimator_tests::harness::view::{self, precision, reject_of_reference, round, unit_roundoff};
use estimator_tests::harness::{Deviation, EquivCase, RowRef, Tolerance, Verdict};
use estimator_tests::ReferenceEkf;
use rand::rngs::StdRng;
use rand::SeedableRng;

/// Random configurations per vector measurement.
const CASES: u64 = 200;
/// As for the single rows (`equivalence.rs`): the two sides differ in evaluation order
/// only. The fused gain `P Hᵀ − Σ uₚ (kₚ·Hᵀ)` is the same sum as `P⁽ʳ⁾ Hᵀ`, regrouped.
const TOL_F64: Tolerance = Tolerance(1e-9);
const TOL_F32: Tolerance = Tolerance(1e-4);

/// What happens to the middle row (row 1) of the vector in a case.
#[derive(Clone, Copy, Debug)]
enum Middle {
    /// A measurement like the others.
    Plain,
    /// A NaN: rejected as non-finite.
    NotFinite,
    /// Far off with a gate of 9: rejected by the gate.
    Outlier,
    /// Switched off in the filter's row mask.
    Disabled,
}

fn check_vectors<F: Filter + Clone>(name: &str, fresh: &F, tol: Tolerance) {
    let (model, pattern, _) = spec_for(name, fresh).unwrap_or_else(|e| panic!("{e}"));
    let rows = RowRef::all(fresh, &model).unwrap_or_else(|e| panic!("{e}"));
    let round = round::<F::Scalar>;
    let n_rounding = model.state_len() as f64 * unit_roundoff::<F::Scalar>();
    for (m, (first, len)) in view::measurement_rows(fresh).into_iter().enumerate() {
        if len < 2 {
            continue;
        }
        let meas_name = &model.measurements[m].name;
        let mut worst = Deviation::default();
        let mut verdicts = [0usize; 2];
        for seed in 0..CASES {
            let middle = match seed % 5 {
                1 => Middle::NotFinite,
                2 => Middle::Outlier,
                3 => Middle::Disabled,
                _ => Middle::Plain,
            };
            let case_seed = 7_000_000 + 1000 * m as u64 + seed;
            let case = EquivCase::new(&model, &pattern, case_seed).rounded::<F::Scalar>();
            let mut reference = case.reference(&model);
            let mut gen = case
                .load(fresh, &model, &pattern)
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            let mut rng = StdRng::seed_from_u64(case_seed);
            let frozen = if seed % 2 == 1 {
                frozen_states(&model, &mut rng)
            } else {
                Vec::new()
            };
            reference.inhibit = (0..model.state_len())
                .map(|i| frozen.contains(&i))
                .collect();
            view::set_inhibited_states(&mut gen, &frozen);
            let mut gate = case.gate[m];
            if let Middle::Outlier = middle {
                gate = Some(9.0);
                view::set_param(&mut gen, &format!("gate_{meas_name}"), &[9.0])
                    .unwrap_or_else(|e| panic!("{e}"));
            }
            if let Middle::Disabled = middle {
                view::set_row(&mut gen, first + 1, false).unwrap_or_else(|e| panic!("{e}"));
            }
            // The vector sample: every row measured at the prior state.
            let mut y: Vec<f64> = (0..len)
                .map(|k| {
                    let row = rows[first + k];
                    let r = case.r[row.meas][row.row];
                    round(
                        measurement(&reference, row, r, &mut rng).unwrap_or_else(|e| panic!("{e}")),
                    )
                })
                .collect();
            match middle {
                Middle::NotFinite => y[1] = f64::NAN,
                Middle::Outlier => {
                    let r = case.r[m][1];
                    let spread = (r + reference.p.max()).sqrt();
                    y[1] = round(y[1] + 1e3 * spread);
                }
                _ => {}
            }
            let what = format!(
                "{name} {} {meas_name} seed {case_seed} ({middle:?}, frozen {frozen:?})",
                precision(fresh)
            );
            // The reference: the rows one after the other (an error-state reset once,
            // after the last row).
            let scales = rounding_scales(&reference, m, &case.r[m]);
            let run = |reference: &mut ReferenceEkf| -> Vec<Verdict> {
                (0..len)
                    .map(|k| {
                        if k == 1 && matches!(middle, Middle::Disabled) {
                            return Err(Reject::Disabled);
                        }
                        let r = case.r[m][k];
                        match reference.update_scalar(m, k, y[k], r, gate) {
                            Ok(i) => Ok((i.nu, i.s)),
                            Err(e) => Err(reject_of_reference(&e)
                                .unwrap_or_else(|| panic!("{what}: reference error {e}"))),
                        }
                    })
                    .collect()
            };
            let want = reference.with_deferred_reset(run);
            let got = view::update_measurement(&mut gen, m, &y, &case.inputs)
                .unwrap_or_else(|e| panic!("{what}: {e}"));
            for (k, (g, w)) in got.iter().zip(&want).enumerate() {
                match (g, w) {
                    (Ok((gnu, gs)), Ok((wnu, ws))) => {
                        let nu_scale = y[k].abs().max(ws.sqrt());
                        let s_bound = tol.0 * ws + n_rounding * scales[k];
                        assert!(
                            (gnu - wnu).abs() <= tol.0 * nu_scale && (gs - ws).abs() <= s_bound,
                            "{what}: row {k}: (ν, s) = ({gnu}, {gs}), reference ({wnu}, {ws})"
                        );
                        verdicts[0] += 1;
                    }
                    (Err(a), Err(b)) => {
                        assert_eq!(a, b, "{what}: row {k}");
                        verdicts[1] += 1;
                    }
                    _ => panic!("{what}: row {k}: generated {g:?}, reference {w:?}"),
                }
            }
            if !matches!(middle, Middle::Plain) {
                assert!(got[1].is_err(), "{what}: the middle row should be rejected");
            }
            let d = filter_deviation(&gen, &reference, &case, &pattern);
            d.assert_within(tol, &what);
            worst = worst.max(d);
        }
        // Most rows are accepted: the fused path, not only its rejections, is what ran.
        assert!(
            verdicts[0] > verdicts[1],
            "{name} {meas_name}: {} accepted, {} rejected",
            verdicts[0],
            verdicts[1]
        );
        eprintln!(
            "{name} {} {meas_name}: worst relative error {:e} at {} ({} rows accepted, {} rejected)",
            precision(fresh),
            worst.max_rel,
            worst.at,
            verdicts[0],
            verdicts[1]
        );
    }
}

/// Per row of measurement `m`, `|Hₖ| |P| |Hₖ|ᵀ + rₖ` at the prior: the magnitude of the
/// terms whose sum is the row's `s`. A later row's `s` is what the earlier rows leave of
/// it; when they measured nearly the same direction, that is a small difference of large
/// terms, and no evaluation order computes it to better than the unit roundoff times this
/// magnitude (the textbook dot-product bound `γₙ |x|ᵀ|y|`, n the state length). Measured:
/// orientation_es f32, accel seed 7001160 — the third row's `s` falls from 10.96 before the
/// vector to 0.0131 after two rows; the fused f32 value is 1.4e-4 off relative (1.9e-6
/// absolute), within `18 · 6e-8 · 11.2 = 1.2e-5` of this bound and far outside 1e-4·s.
/// In f64 the bound is negligible.
fn rounding_scales(reference: &ReferenceEkf, m: usize, r: &[f64]) -> Vec<f64> {
    let lin = reference
        .linearize_measurement(m)
        .unwrap_or_else(|e| panic!("{e}"));
    let p = reference.p.abs();
    (0..lin.value.len())
        .map(|k| {
            let h = lin.jacobian.rows(k, 1).abs();
            (&h * &p * h.transpose())[(0, 0)] + r[k]
        })
        .collect()
}

macro_rules! vector_tests {
    ($name:ident) => {
        mod $name {
            use super::*;
            use generated::{f32::$name::Filter as F32, f64::$name::Filter as F64};
            #[test]
            fn vectors_f64() {
                check_vectors(stringify!($name), &F64::new(), TOL_F64);
            }
            #[test]
            fn vectors_f32() {
                check_vectors(stringify!($name), &F32::new(), TOL_F32);
            }
        }
    };
}

generated::for_each_filter!(vector_tests);

/// The forms of an error-state vector update the shipped specs do not compile (their
/// vectors all fuse): the rows one after the other with the unrolled correction (fusing
/// switched off), and with the shared loop (`RankOneStyle::Looped`, the size-first form),
/// each with its one deferred reset — through the interpreter of the same IR, against the
/// same reference semantics.
mod error_state_forms {
    use super::*;
    use codegen::interp::Interpreter;
    use codegen::lower::program::{self, RankOneStyle};
    use codegen::lower::LoweredFilter;

    fn interpreter(name: &str, style: RankOneStyle, fuse: bool) -> Interpreter<f64> {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../estimator-spec/specs")
            .join(format!("{name}.est"));
        let spec = estimator_spec::load_file(&path).expect("shipped spec");
        let mut lf = LoweredFilter::new(&spec);
        for v in &mut lf.vectors {
            v.fused &= fuse;
        }
        Interpreter::new(&lf, &program::build(&lf, style))
    }

    #[test]
    fn rows_one_after_the_other_and_looped() {
        for name in ["tracking_es", "orientation_es"] {
            let unfused = interpreter(name, RankOneStyle::Unrolled, false);
            check_vectors(name, &unfused, TOL_F64);
            let looped = interpreter(name, RankOneStyle::Looped, true);
            check_vectors(name, &looped, TOL_F64);
        }
    }
}
