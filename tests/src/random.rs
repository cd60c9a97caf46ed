//! Seeded random test cases: a state with unit quaternions, an SPD covariance, parameters
//! near their defaults and inputs, all from one seed.

use estimator_spec::model::{Estimator, Type};
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use crate::ekf::ReferenceEkf;

/// One random filter state.
#[derive(Clone, Debug, PartialEq)]
pub struct RandomCase {
    pub x: DVector<f64>,
    pub p: DMatrix<f64>,
    pub params: Vec<f64>,
    pub inputs: Vec<f64>,
}

fn unit(rng: &mut StdRng) -> f64 {
    rng.random_range(-1.0..1.0)
}

/// A uniformly distributed unit quaternion (rejection sampling in the 4-ball).
fn unit_quaternion(rng: &mut StdRng) -> [f64; 4] {
    loop {
        let v = [unit(rng), unit(rng), unit(rng), unit(rng)];
        let n2: f64 = v.iter().map(|a| a * a).sum();
        if n2 > 1e-4 && n2 <= 1.0 {
            let n = n2.sqrt();
            return v.map(|a| a / n);
        }
    }
}

impl RandomCase {
    /// Deterministic for a given `seed`:
    /// - quaternion blocks: uniform unit quaternions; other blocks: `init + σ·u` with
    ///   `σ² = init_var`, `u` uniform in [-1, 1];
    /// - `P = D (A Aᵀ / n + 0.1 I) D` with `A` uniform in [-1, 1] and `D = diag(σ)`: SPD, with
    ///   correlations between all states and the spec's variance scales;
    /// - parameters: `default + 0.05·u·max(|default|, 0.1)`; inputs uniform in [-1, 1].
    pub fn new(model: &Estimator, seed: u64) -> Self {
        let mut rng = StdRng::seed_from_u64(seed);
        let n = model.state_len();
        let sigma: Vec<f64> = model
            .initial_variance()
            .iter()
            .map(|v| v.max(0.0).sqrt())
            .collect();
        let mut x = DVector::from_vec(model.initial_state());
        for block in &model.states {
            let range = block.offset..block.offset + block.len();
            if block.ty == Type::Quat {
                for (i, q) in range.zip(unit_quaternion(&mut rng)) {
                    x[i] = q;
                }
            } else {
                for i in range {
                    x[i] += sigma[i] * unit(&mut rng);
                }
            }
        }
        let a = DMatrix::from_fn(n, n, |_, _| unit(&mut rng));
        let d = DMatrix::from_diagonal(&DVector::from_vec(sigma));
        let core = &a * a.transpose() / n.max(1) as f64 + DMatrix::identity(n, n) * 0.1;
        let p = &d * core * &d;
        let params = model
            .default_params()
            .iter()
            .map(|v| v + 0.05 * unit(&mut rng) * v.abs().max(0.1))
            .collect();
        let inputs = (0..model.input_len()).map(|_| unit(&mut rng)).collect();
        RandomCase {
            x,
            p,
            params,
            inputs,
        }
    }
}

impl ReferenceEkf {
    /// A filter over `model` started from the random case of `seed`.
    pub fn random(model: Estimator, seed: u64) -> Self {
        let case = RandomCase::new(&model, seed);
        let mut ekf = ReferenceEkf::new(model);
        ekf.x = case.x;
        ekf.p = case.p;
        ekf.params = case.params;
        ekf.inputs = case.inputs;
        ekf
    }
}
