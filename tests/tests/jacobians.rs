//! Dual-number Jacobians against central finite differences and against the closed form
//! of the tracking model's process Jacobian; prediction with and without noise; and the
//! symbolic Jacobians of `codegen` (sparse rows of graph expressions) against the dual
//! numbers at random points of every spec, structural zeros included.

mod common;

use common::*;
use estimator_spec::model::Estimator;
use estimator_tests::{measurement_jacobian, process_jacobian, RandomCase, ReferenceEkf};
use nalgebra::DMatrix;

/// Central differences of `f` at `x`, step `h_j = 1e-5 · max(1, |x_j|)`.
fn central_difference(x: &[f64], f: impl Fn(&[f64]) -> Vec<f64>) -> DMatrix<f64> {
    let rows = f(x).len();
    let mut jac = DMatrix::zeros(rows, x.len());
    for j in 0..x.len() {
        let h = 1e-5 * x[j].abs().max(1.0);
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[j] += h;
        xm[j] -= h;
        let (fp, fm) = (f(&xp), f(&xm));
        for i in 0..rows {
            jac[(i, j)] = (fp[i] - fm[i]) / (xp[j] - xm[j]);
        }
    }
    jac
}

// Tolerance of the finite-difference comparisons: the central difference has truncation
// error h²/6·|f'''| ≲ 1e-10·|f'''| and rounding error ≈ eps·|f|/h ≲ 1e-10 for the O(10)
// values of these models, so 1e-6 leaves a wide margin while still catching any wrong
// entry (the smallest non-zero entries are dt/2·|q_i| ~ 1e-3).
const FD_TOL: f64 = 1e-6;

#[test]
fn process_jacobian_matches_central_differences() {
    let m = tracking();
    for seed in SEEDS {
        let case = RandomCase::new(&m, seed);
        let (p, u) = (&case.params, &case.inputs);
        let dual = process_jacobian(&m, case.x.as_slice(), p, u, 0.04)
            .expect("process evaluates")
            .jacobian;
        let fd = central_difference(case.x.as_slice(), |x| {
            m.eval_process(x, p, u, 0.04).expect("evaluates")
        });
        let d = max_diff(&dual, &fd);
        assert!(d < FD_TOL, "seed {seed}: max |F_dual - F_fd| = {d:e}");
    }
}

#[test]
fn measurement_jacobians_match_central_differences() {
    let m = tracking();
    for seed in SEEDS {
        let case = RandomCase::new(&m, seed);
        let (p, u) = (&case.params, &case.inputs);
        for (k, meas) in m.measurements.iter().enumerate() {
            let dual = measurement_jacobian(&m, k, case.x.as_slice(), p, u)
                .expect("evaluates")
                .jacobian;
            let fd = central_difference(case.x.as_slice(), |x| {
                m.eval_measurement(k, x, p, u).expect("evaluates")
            });
            let d = max_diff(&dual, &fd);
            assert!(
                d < FD_TOL,
                "{} seed {seed}: max |H_dual - H_fd| = {d:e}",
                meas.name
            );
        }
    }
}

/// F of the tracking process written out: r⁺ = r + dt v, v⁺ = v + dt a, and
/// q⁺ = q + dt/2 Ω(w) q, so ∂q⁺/∂q = I + dt/2 Ω(w) and ∂q⁺/∂w = dt/2 Ξ(q) with
/// Ω(w) q = Ξ(q) w; every other block is the identity.
fn closed_form_f(m: &Estimator, x: &[f64], dt: f64) -> DMatrix<f64> {
    let n = m.state_len();
    let o = |name| state_offset(m, name);
    let mut f = DMatrix::identity(n, n);
    for i in 0..3 {
        f[(o("r") + i, o("v") + i)] = dt;
        f[(o("v") + i, o("a") + i)] = dt;
    }
    let [q0, q1, q2, q3] = [0, 1, 2, 3].map(|i| x[o("q") + i]);
    let [p, q, r] = [0, 1, 2].map(|i| x[o("w") + i]);
    let omega = [
        [0.0, -p, -q, -r],
        [p, 0.0, r, -q],
        [q, -r, 0.0, p],
        [r, q, -p, 0.0],
    ];
    let xi = [[-q1, -q2, -q3], [q0, -q3, q2], [q3, q0, -q1], [-q2, q1, q0]];
    for i in 0..4 {
        for j in 0..4 {
            f[(o("q") + i, o("q") + j)] += dt / 2.0 * omega[i][j];
        }
        for j in 0..3 {
            f[(o("q") + i, o("w") + j)] = dt / 2.0 * xi[i][j];
        }
    }
    f
}

#[test]
fn process_jacobian_equals_the_closed_form() {
    let m = tracking();
    for (seed, dt) in SEEDS.iter().zip([0.04, 0.01, 0.1, 0.5, 1.0, 0.04]) {
        let case = RandomCase::new(&m, *seed);
        let dual = process_jacobian(&m, case.x.as_slice(), &case.params, &case.inputs, dt)
            .expect("evaluates")
            .jacobian;
        let want = closed_form_f(&m, case.x.as_slice(), dt);
        // Same products in both, up to the order of a few additions.
        let d = max_diff(&dual, &want);
        assert!(d < 1e-14, "seed {seed} dt {dt}: {d:e}");
    }
}

/// The tracking model without process noise and without renormalisation.
fn noiseless(mut m: Estimator) -> Estimator {
    for b in &mut m.states {
        b.noise = None;
        b.renormalize = false;
    }
    m
}

#[test]
fn noiseless_predict_of_the_linear_part_is_exact() {
    let m = noiseless(tracking());
    let (r, v, a) = (
        state_offset(&m, "r"),
        state_offset(&m, "v"),
        state_offset(&m, "a"),
    );
    for seed in SEEDS {
        let dt = 0.04;
        let mut ekf = ReferenceEkf::random(m.clone(), seed);
        let (x0, p0) = (ekf.x.clone(), ekf.p.clone());
        ekf.predict(dt, &[]).expect("predict");
        for i in 0..3 {
            assert_eq!(ekf.x[r + i], x0[r + i] + dt * x0[v + i], "r seed {seed}");
            assert_eq!(ekf.x[v + i], x0[v + i] + dt * x0[a + i], "v seed {seed}");
            assert_eq!(ekf.x[a + i], x0[a + i], "a seed {seed}");
        }
        // The (r, v, a) rows of F do not involve the other states, so the (r, v, a) block
        // of P⁺ is F_lin P_lin F_linᵀ with F_lin = [[I, dt I, 0], [0, I, dt I], [0, 0, I]].
        let mut f_lin = DMatrix::<f64>::identity(9, 9);
        for i in 0..3 {
            f_lin[(i, 3 + i)] = dt;
            f_lin[(3 + i, 6 + i)] = dt;
        }
        assert_eq!((r, v, a), (0, 3, 6), "tracking lays out r, v, a first");
        let p_lin = p0.view((0, 0), (9, 9)).into_owned();
        let want = &f_lin * p_lin * f_lin.transpose();
        let got = ekf.p.view((0, 0), (9, 9)).into_owned();
        let d = max_diff(&got, &want);
        assert!(d <= 1e-13 * max_abs(&want), "seed {seed}: {d:e}");
    }
}

#[test]
fn predict_adds_dt_times_the_noise_density() {
    let m = tracking();
    for (seed, dt) in SEEDS.iter().zip([0.04, 0.01, 0.1, 0.5, 1.0, 0.04]) {
        let mut ekf = ReferenceEkf::random(m.clone(), *seed);
        let f = closed_form_f(&m, ekf.x.as_slice(), dt);
        let want_fpf = &f * &ekf.p * f.transpose();
        ekf.predict(dt, &[]).expect("predict");
        let added = &ekf.p - want_fpf;
        // Qc of tracking.est, per block, element by element (r, v and q have none).
        let qc = [("a", 1.0), ("w", 1.0), ("b_g", 1e-8)];
        let mut want = DMatrix::zeros(m.state_len(), m.state_len());
        for (name, density) in qc {
            let b = m.state(name).expect("block");
            for i in 0..b.len() {
                want[(b.offset + i, b.offset + i)] = dt * density;
            }
        }
        // FPFᵀ is recomputed in a different association order: rounding of O(100) entries.
        let d = max_diff(&added, &want);
        assert!(d < 1e-11, "seed {seed}: {d:e}");
        let q = state_offset(&m, "q");
        let norm = ekf.x.rows(q, 4).norm();
        assert!((norm - 1.0).abs() < 1e-15, "q renormalised: {norm}");
    }
}

#[test]
fn a_discrete_variance_is_added_whatever_the_period() {
    use estimator_spec::model::{NoiseKind, ProcessNoise};
    let mut m = tracking();
    let values = vec![0.5, 0.25, 0.125];
    let w = m
        .states
        .iter()
        .position(|b| b.name == "w")
        .expect("w block");
    m.states[w].noise = Some(ProcessNoise {
        kind: NoiseKind::Variance,
        values: values.clone(),
    });
    let off = m.states[w].offset;
    for dt in [0.01, 0.04, 1.0] {
        let q = ReferenceEkf::new(m.clone()).process_noise(dt);
        for (i, v) in values.iter().enumerate() {
            assert_eq!(q[(off + i, off + i)], *v, "dt {dt}");
        }
        // The density blocks still scale with dt (a: Qc = 1), the blocks without noise
        // get none (r).
        let a = m
            .states
            .iter()
            .find(|b| b.name == "a")
            .expect("a block")
            .offset;
        assert_eq!(q[(a, a)], dt * 1.0);
        assert_eq!(q[(0, 0)], 0.0);
        let off_diagonal = q
            .iter()
            .enumerate()
            .filter(|(k, _)| k % (m.state_len() + 1) != 0);
        assert!(
            off_diagonal.map(|(_, v)| *v).all(|v| v == 0.0),
            "Qd is diagonal"
        );
    }
}

// ---------------------------------------------------------------------------------------
// The symbolic Jacobians of codegen against the dual numbers, for every spec.

mod symbolic {
    use codegen::elaborate::SymbolicModel;
    use codegen::sym::ExprId;
    use estimator_spec::model::Estimator;
    use estimator_tests::harness::cases::spec_files;
    use estimator_tests::{measurement_jacobian, process_jacobian, RandomCase};
    use nalgebra::DMatrix;

    /// Random points per spec.
    const POINTS: u64 = 50;

    /// Both sides evaluate the same derivative in different association orders: a few
    /// roundings of entries built from O(10) values.
    const TOL: f64 = 1e-12;

    fn specs() -> Vec<Estimator> {
        let files = spec_files().unwrap_or_else(|e| panic!("{e}"));
        assert!(!files.is_empty());
        files
            .iter()
            .map(|p| {
                estimator_spec::load_file(p)
                    .unwrap_or_else(|d| panic!("{}:\n{}", p.display(), d.render(false)))
            })
            .collect()
    }

    /// The evaluation environment of `model.graph`, indexed by symbol id.
    fn env(model: &SymbolicModel, x: &[f64], params: &[f64], inputs: &[f64], dt: f64) -> Vec<f64> {
        let mut env = vec![f64::NAN; model.graph.symbol_count()];
        let mut bind = |e: ExprId, v: f64| {
            let id = model
                .graph
                .symbol_id(e)
                .unwrap_or_else(|| panic!("{e:?} is not a symbol"));
            env[id.index()] = v;
        };
        let s = &model.symbols;
        assert_eq!(
            (s.states.len(), s.params.len(), s.inputs.len()),
            (x.len(), params.len(), inputs.len())
        );
        for (&e, &v) in s.states.iter().zip(x) {
            bind(e, v);
        }
        for (&e, &v) in s.params.iter().zip(params) {
            bind(e, v);
        }
        for (&e, &v) in s.inputs.iter().zip(inputs) {
            bind(e, v);
        }
        bind(s.dt, dt);
        env
    }

    /// Compares sparse symbolic rows with a dense dual Jacobian; every entry absent from
    /// the rows must be exactly zero in `dual`.
    fn compare(
        what: &str,
        model: &SymbolicModel,
        rows: &[Vec<(usize, ExprId)>],
        env: &[f64],
        dual: &DMatrix<f64>,
    ) {
        assert_eq!(rows.len(), dual.nrows(), "{what}: rows");
        for (i, row) in rows.iter().enumerate() {
            let mut present = vec![false; dual.ncols()];
            for &(j, e) in row {
                assert!(j < dual.ncols(), "{what}: column {j} out of range");
                present[j] = true;
                let (sym, want) = (model.graph.eval(e, env), dual[(i, j)]);
                assert!(
                    (sym - want).abs() <= TOL * want.abs().max(1.0),
                    "{what}: ∂[{i}]/∂x[{j}] symbolic {sym:e}, dual {want:e}"
                );
            }
            for (j, _) in present.iter().enumerate().filter(|(_, p)| !**p) {
                assert_eq!(
                    dual[(i, j)],
                    0.0,
                    "{what}: ∂[{i}]/∂x[{j}] is structurally zero but the dual is not"
                );
            }
        }
    }

    #[test]
    fn process_jacobians_equal_the_dual_derivatives() {
        for spec in specs() {
            let mut model = SymbolicModel::new(&spec);
            let rows = model.process_jacobian();
            for seed in 0..POINTS {
                let case = RandomCase::new(&spec, seed);
                let dt = spec.period.default * (0.5 + seed as f64 / POINTS as f64);
                let what = format!("{} F seed {seed}", spec.name);
                let x = case.x.as_slice();
                let env = env(&model, x, &case.params, &case.inputs, dt);
                let lin = process_jacobian(&spec, x, &case.params, &case.inputs, dt)
                    .unwrap_or_else(|e| panic!("{what}: {e}"));
                let f = model.graph.eval_many(&model.next_state, &env);
                for (i, (a, b)) in f.iter().zip(lin.value.iter()).enumerate() {
                    assert!(
                        (a - b).abs() <= TOL * b.abs().max(1.0),
                        "{what}: f[{i}] {a} vs {b}"
                    );
                }
                compare(&what, &model, &rows, &env, &lin.jacobian);
            }
        }
    }

    #[test]
    fn measurement_jacobians_equal_the_dual_derivatives() {
        for spec in specs() {
            let mut model = SymbolicModel::new(&spec);
            for (m, meas) in spec.measurements.iter().enumerate() {
                let rows = model.measurement_jacobian(m);
                for seed in 0..POINTS {
                    let case = RandomCase::new(&spec, 1000 + seed);
                    let what = format!("{} H of {} seed {seed}", spec.name, meas.name);
                    let x = case.x.as_slice();
                    // A measurement model sees the period at its nominal value.
                    let env = env(&model, x, &case.params, &case.inputs, spec.period.default);
                    let lin = measurement_jacobian(&spec, m, x, &case.params, &case.inputs)
                        .unwrap_or_else(|e| panic!("{what}: {e}"));
                    let h = model.graph.eval_many(&model.measurements[m], &env);
                    for (i, (a, b)) in h.iter().zip(lin.value.iter()).enumerate() {
                        assert!(
                            (a - b).abs() <= TOL * b.abs().max(1.0),
                            "{what}: h[{i}] {a} vs {b}"
                        );
                    }
                    compare(&what, &model, &rows, &env, &lin.jacobian);
                }
            }
        }
    }
}
