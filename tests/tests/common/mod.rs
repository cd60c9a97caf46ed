//! Helpers shared by the integration tests.
#![allow(dead_code)]

use estimator_spec::model::Estimator;
use estimator_tests::specs;
use nalgebra::DMatrix;

/// The tracking spec, checked; a test fails with the rendered diagnostics otherwise.
pub fn tracking() -> Estimator {
    specs::tracking().unwrap_or_else(|d| panic!("tracking.est does not check:\n{d}"))
}

/// The seeds every randomised test runs over.
pub const SEEDS: [u64; 6] = [1, 2, 3, 17, 42, 2024];

pub fn max_abs(m: &DMatrix<f64>) -> f64 {
    m.iter().fold(0.0, |a, v| a.max(v.abs()))
}

/// Largest absolute element-wise difference.
pub fn max_diff(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    assert_eq!(a.shape(), b.shape());
    max_abs(&(a - b))
}

/// The bit patterns of a matrix or vector, for bit-identity checks.
pub fn bits<R: nalgebra::Dim, C: nalgebra::Dim, S: nalgebra::RawStorage<f64, R, C>>(
    m: &nalgebra::Matrix<f64, R, C, S>,
) -> Vec<u64> {
    m.iter().map(|v| v.to_bits()).collect()
}

/// Flat offset of parameter `name`.
pub fn param_offset(model: &Estimator, name: &str) -> usize {
    let i = model
        .params
        .iter()
        .position(|p| p.name == name)
        .unwrap_or_else(|| panic!("no param {name}"));
    model.param_offsets()[i]
}

/// Flat offset of state block `name`.
pub fn state_offset(model: &Estimator, name: &str) -> usize {
    model
        .state(name)
        .unwrap_or_else(|| panic!("no state {name}"))
        .offset
}

pub fn meas_index(model: &Estimator, name: &str) -> usize {
    model
        .measurements
        .iter()
        .position(|m| m.name == name)
        .unwrap_or_else(|| panic!("no measurement {name}"))
}
