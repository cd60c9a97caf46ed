//! Every `predict` strategy of the lowering (`PredictStrategy`), run by an interpreter of
//! its steps exactly as the emitted code runs them — steps marked `load_cov` read the
//! covariance as the earlier steps left it in memory, the others the covariance the
//! function started with — against the dense `F P Fᵀ + Qd` of the same spec, F evaluated
//! from the symbolic Jacobian. The specs are small and chosen for the chained strategy's
//! cases: a chain of shears (r ← v ← a), a swap (rows with a zero diagonal), a rotation (a
//! group whose own block is dense), a cycle between two rows referenced by a third, and
//! the quaternion kinematics (a group split into its block and its shear, the block
//! conjugated in the quaternion basis), with body rates (a right product) and with rates
//! in the reference frame (a left product).

use codegen::lower::{LowerOptions, LoweredFilter, PredictStrategy, Target};

const SPECS: &[(&str, &str)] = &[
    (
        "chain",
        "estimator chain; period Te = 0.04;
         state r: vec3 { init_var = 2.0; noise density = 1e-2; }
         state v: vec3 { init_var = 1.0; }
         state a: vec3 { init_var = 1.0; noise variance = 0.3; }
         process { r = r + Te * v; v = v + Te * a; }
         measurement pos: vec3 { model = r; variance = 1.0; }",
    ),
    (
        "swap",
        "estimator swap; period Te = 0.04;
         state x: scalar { init_var = 1.0; noise density = 0.5; }
         state y: scalar { init_var = 2.0; }
         state z: scalar { init_var = 3.0; }
         process { x = y; y = x; z = z + Te * x; }
         measurement m: scalar { model = x + z; variance = 1.0; }",
    ),
    (
        "rotation",
        "estimator rotation; period Te = 0.04;
         param c: scalar = 0.8; param s: scalar = 0.6;
         state x: scalar { init_var = 1.0; noise density = 0.1; }
         state y: scalar { init_var = 1.0; noise density = 0.2; }
         state b: scalar { init_var = 0.5; }
         process { x = c * x - s * y + Te * b; y = s * x + c * y; }
         measurement m: scalar { model = x; variance = 1.0; }",
    ),
    (
        "cycle",
        "estimator cycle; period Te = 0.04;
         state x: scalar { init_var = 1.0; noise density = 0.1; }
         state y: scalar { init_var = 1.0; }
         state z: scalar { init_var = 1.0; }
         state w: scalar { init_var = 1.0; }
         process { x = x + Te * y; y = y - Te * x + Te * w; z = z + Te * x * x; }
         measurement m: scalar { model = z; variance = 1.0; }",
    ),
    (
        "quaternion",
        "estimator quaternion; period Te = 0.04;
         state q: quat { init = [1, 0, 0, 0]; init_var = 0.1; noise density = 1e-6; }
         state w: vec3 { init_var = 0.1; noise density = 1.0; }
         state b: vec3 { init_var = 1e-3; noise density = 1e-8; }
         process { q = q + Te / 2 * omega(w) * q; }
         measurement gyro: vec3 { model = w + b; variance = 1e-4; }",
    ),
    (
        // Rates in the reference frame: q̇ = ½ (0, w) ⊗ q, a left product (the quaternion
        // basis then mixes the other index of its coefficients).
        "quaternion_left",
        "estimator quaternion_left; period Te = 0.04;
         state q: quat { init = [1, 0, 0, 0]; init_var = 0.1; }
         state w: vec3 { init_var = 0.1; noise density = 1.0; }
         process {
             let l = [[0, -w[0], -w[1], -w[2]],
                      [w[0], 0, -w[2], w[1]],
                      [w[1], w[2], 0, -w[0]],
                      [w[2], -w[1], w[0], 0]];
             q = q + Te / 2 * l * q;
         }
         measurement gyro: vec3 { model = w; variance = 1e-4; }",
    ),
];

const STRATEGIES: [PredictStrategy; 4] = [
    PredictStrategy::Cheapest,
    PredictStrategy::Chained,
    PredictStrategy::Staged,
    PredictStrategy::Expanded,
];

/// xorshift64*: deterministic values in [lo, hi).
struct Rng(u64);

impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let bits = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11;
        lo + (hi - lo) * (bits as f64 / (1u64 << 53) as f64)
    }
}

/// Values of every module-wide symbol: random states, parameters, noises, inputs, the
/// period, and an SPD covariance `A Aᵀ + I` on the stored pattern.
fn environment(lf: &LoweredFilter, rng: &mut Rng) -> (Vec<f64>, Vec<f64>) {
    let n = lf.spec.state_len();
    let mut env = vec![f64::NAN; lf.model.graph.symbol_count()];
    let set = |env: &mut Vec<f64>, e, v| {
        let s = lf.model.graph.symbol_id(e).expect("a symbol");
        env[s.index()] = v;
    };
    for &e in &lf.model.symbols.states {
        set(&mut env, e, rng.uniform(-1.0, 1.0));
    }
    for &e in lf
        .model
        .symbols
        .params
        .iter()
        .chain(&lf.model.symbols.inputs)
    {
        set(&mut env, e, rng.uniform(0.5, 1.5));
    }
    for e in lf.noise_params.iter().flatten() {
        set(&mut env, *e, rng.uniform(0.1, 1.0));
    }
    set(&mut env, lf.model.symbols.dt, rng.uniform(0.02, 0.08));
    let a: Vec<Vec<f64>> = (0..n)
        .map(|_| (0..n).map(|_| rng.uniform(-1.0, 1.0)).collect())
        .collect();
    let p: Vec<f64> = lf
        .covariance
        .entries
        .iter()
        .map(|&(i, j)| {
            let dot: f64 = (0..n).map(|k| a[i][k] * a[j][k]).sum();
            dot + if i == j { 1.0 } else { 0.0 }
        })
        .collect();
    for (&e, &v) in lf.cov_symbols.iter().zip(&p) {
        set(&mut env, e, v);
    }
    (env, p)
}

/// Runs the predict steps: returns the new state elements it writes and P afterwards.
fn interpret(
    lf: &LoweredFilter,
    mut env: Vec<f64>,
    mut p: Vec<f64>,
) -> (Vec<Option<f64>>, Vec<f64>) {
    let cov_ids: Vec<usize> = lf
        .cov_symbols
        .iter()
        .map(|&e| lf.model.graph.symbol_id(e).expect("a symbol").index())
        .collect();
    let initial: Vec<f64> = cov_ids.iter().map(|&s| env[s]).collect();
    let mut x = vec![None; lf.spec.state_len()];
    for step in &lf.predict.steps {
        for (k, &s) in cov_ids.iter().enumerate() {
            env[s] = if step.load_cov { p[k] } else { initial[k] };
        }
        let values = step.program.eval(&env);
        for (target, v) in step.targets.iter().zip(values) {
            match *target {
                Target::Local(s) => {
                    if s.index() >= env.len() {
                        env.resize(s.index() + 1, f64::NAN);
                    }
                    env[s.index()] = v;
                }
                Target::State(i) => x[i] = Some(v),
                Target::Cov(k) => p[k] = v,
            }
        }
    }
    (x, p)
}

/// The dense `F P Fᵀ + Qd` on the stored entries, and `f(x)`.
fn dense(lf: &mut LoweredFilter, env: &[f64], p: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let n = lf.spec.state_len();
    let mut full = vec![vec![0.0; n]; n];
    for (&(i, j), &v) in lf.covariance.entries.iter().zip(p) {
        full[i][j] = v;
        full[j][i] = v;
    }
    let rows = lf.model.process_jacobian();
    let mut f = vec![vec![0.0; n]; n];
    for (i, row) in rows.iter().enumerate() {
        for &(k, e) in row {
            f[i][k] = lf.model.graph.eval(e, env);
        }
    }
    let dt = lf.model.graph.eval(lf.model.symbols.dt, env);
    let mut q = vec![0.0; n];
    for block in &lf.spec.states {
        if let Some(noise) = &block.noise {
            for k in 0..block.len() {
                let i = block.offset + k;
                let value = lf.model.graph.eval(lf.noise_params[i].expect("noise"), env);
                q[i] = match noise.kind {
                    estimator_spec::model::NoiseKind::Density => dt * value,
                    estimator_spec::model::NoiseKind::Variance => value,
                };
            }
        }
    }
    let new_p = lf
        .covariance
        .entries
        .iter()
        .map(|&(i, j)| {
            let mut s = if i == j { q[i] } else { 0.0 };
            for k in 0..n {
                for l in 0..n {
                    s += f[i][k] * full[k][l] * f[j][l];
                }
            }
            s
        })
        .collect();
    let x = lf
        .model
        .next_state
        .iter()
        .map(|&e| lf.model.graph.eval(e, env))
        .collect();
    (x, new_p)
}

#[test]
fn every_strategy_computes_f_p_ft_plus_qd() {
    for &(name, source) in SPECS {
        let spec = estimator_spec::parse_str(&format!("{name}.est"), source)
            .unwrap_or_else(|d| panic!("{name}: {d:?}"));
        for strategy in STRATEGIES {
            let opts = LowerOptions {
                predict: strategy,
                ..LowerOptions::default()
            };
            let mut lf = LoweredFilter::with_options(&spec, &opts)
                .unwrap_or_else(|e| panic!("{name} {strategy:?}: {e}"));
            for seed in 1..=20u64 {
                let mut rng = Rng(0x9e37_79b9_7f4a_7c15 ^ seed);
                let (env, p) = environment(&lf, &mut rng);
                let (x_got, p_got) = interpret(&lf, env.clone(), p.clone());
                let (x_want, p_want) = dense(&mut lf, &env, &p);
                let scale = p_want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for (k, (g, w)) in p_got.iter().zip(&p_want).enumerate() {
                    assert!(
                        (g - w).abs() <= 1e-12 * scale,
                        "{name} {strategy:?} seed {seed}: P slot {k} = {g}, dense {w}"
                    );
                }
                for (i, w) in x_want.iter().enumerate() {
                    let g = x_got[i].unwrap_or(
                        env[lf
                            .model
                            .graph
                            .symbol_id(lf.model.symbols.states[i])
                            .expect("a symbol")
                            .index()],
                    );
                    assert!(
                        (g - w).abs() <= 1e-12 * w.abs().max(1.0),
                        "{name} {strategy:?} seed {seed}: x[{i}] = {g}, f(x) = {w}"
                    );
                }
            }
        }
    }
}

/// The chained strategy is the one kept for the tracking-like kinematics, and it splits
/// the quaternion group into its block and its shear (so the op count is the sum of both),
/// the block conjugated in the quaternion basis.
#[test]
fn the_quaternion_kinematics_are_chained() {
    let (_, source) = SPECS
        .iter()
        .find(|(n, _)| *n == "quaternion")
        .expect("spec");
    let spec = estimator_spec::parse_str("quaternion.est", source).expect("valid");
    let cost = |strategy| {
        let lf = LoweredFilter::with_options(
            &spec,
            &LowerOptions {
                predict: strategy,
                ..LowerOptions::default()
            },
        )
        .expect("lowers");
        let ir = codegen::lower::program::build(&lf, codegen::lower::RankOneStyle::DEFAULT);
        ir.ops(&ir.predict).core.total()
    };
    let cheapest = cost(PredictStrategy::Cheapest);
    assert_eq!(cheapest, cost(PredictStrategy::Chained));
    assert!(cheapest < cost(PredictStrategy::Staged));
    assert!(cheapest < cost(PredictStrategy::Expanded));
    // Its 4×4 block `(I + Te/2 Ω) P (I + Te/2 Ω)ᵀ` goes through the quaternion basis (the
    // test above holds that form to the dense F P Fᵀ).
    for name in ["quaternion", "quaternion_left"] {
        let (_, source) = SPECS.iter().find(|(n, _)| *n == name).expect("spec");
        let spec = estimator_spec::parse_str(&format!("{name}.est"), source).expect("valid");
        let lf = LoweredFilter::new(&spec);
        let labels: Vec<&str> = lf.predict.steps.iter().map(|s| s.label).collect();
        assert!(
            labels.contains(&"quaternion block: coefficients mixed by A"),
            "{name}: {labels:?}"
        );
        assert!(
            !labels.contains(&"factor: U = A P (its own block)"),
            "{name}: {labels:?}"
        );
        // q⁺ = F_qq q from F's locals.
        let linear = "x⁺ = F_RR x_R (rows linear in their own block)";
        assert!(labels.contains(&linear), "{name}: {labels:?}");
    }
}

/// The tracking observer's predict computes `Te/2 q_k · P_wiwj` once for the two w columns
/// that need it (P_ww is dense there), and `Te·P_vivj` once for two shears.
#[test]
fn products_are_shared_across_in_place_steps() {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../estimator-spec/specs/tracking.est");
    let spec = estimator_spec::load_file(&path).expect("valid");
    let lf = LoweredFilter::new(&spec);
    let shared: usize = lf
        .predict
        .steps
        .iter()
        .filter(|s| s.label == "products shared by later steps")
        .map(|s| s.targets.len())
        .sum();
    // 12 of P_ww (4 components of q × 3 pairs of w) and 6 of the chain.
    assert!(shared >= 18, "{shared} shared products");
}
