//! Criterion benchmarks of the generated tracking filter (`generated::f64::tracking`)
//! against the dense reference EKF (`estimator_tests::ReferenceEkf`), in the same run:
//!
//! - `predict`: one 40 ms prediction step;
//! - `update/<row>`: each of the 15 scalar measurement rows;
//! - `step_40ms`: predict + 3 gyro + 3 accelerometer + 3 magnetometer rows (one IMU period),
//!   with the f32 filter, the IR interpreter and the generated C (`generated_c::f64`,
//!   gcc `-O2 -ffp-contract=off`, called through FFI; checked bit-identical first) as
//!   further entries;
//! - `imu_step/<filter>` and `mag_step/<filter>`: additive `tracking` against its
//!   error-state twin `tracking_es`, f64 and f32 ([`error_state`]).
//!
//! Both filters start from the same non-trivial state: a random unit quaternion, non-zero
//! rates and bias, and the dense, converged covariance of a few hundred steps of the
//! generated filter on a synthetic flight (measurements from a simulated truth plus noise).
//! The measured values are those of the next step of that flight, so every update is
//! accepted and moves the state. Each iteration starts from a fresh copy of the filter
//! (`iter_batched_ref`, copy not timed), so nothing drifts. The reference runs in the
//! plain form `P ← P − K H P`, the same algebra as the generated code; before measuring,
//! one full step of both is checked to agree.
//!
//! Run: `cargo bench -p estimator-tests --bench tracking`.

use generated::f32::tracking as gen32;
use generated::f64::tracking::{self as gen, Filter, Inputs, Row};
use generated_c::f64::tracking as cgen;

/// The spec benchmarked (`estimator-spec/specs/<SPEC>.est`).
const SPEC: &str = "tracking";

include!("common/filter_bench.rs");

#[path = "common/error_state.rs"]
mod error_state;

criterion_group! {
    name = tracking;
    config = config();
    targets = benches, error_state::benches
}
criterion_main!(tracking);
