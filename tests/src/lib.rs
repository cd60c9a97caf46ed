//! The dense reference EKF: textbook matrix algebra over nalgebra, with Jacobians taken by
//! dual numbers over the spec's own evaluator, independent of the symbolic derivatives.
//!
//! [`ReferenceEkf`] runs any checked [`Estimator`](estimator_spec::model::Estimator):
//! `predict` (x ← f(x), P ← F P Fᵀ + Qd), scalar updates that mirror what the generated
//! code does (rejection rules included), and the batch vector update for comparison;
//! [`safeguard`]: the spec's covariance safeguards after each prediction.
//! [`random`] builds seeded random test cases.

pub mod ekf;
pub mod harness;
pub mod jacobian;
pub mod manifold;
pub mod random;
pub mod safeguard;
pub mod specs;
pub mod update;

pub use ekf::{ReferenceEkf, UpdateForm};
pub use jacobian::{measurement_jacobian, process_jacobian, Linearization};
pub use random::RandomCase;
pub use update::{Innovation, Reject};
