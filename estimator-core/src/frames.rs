//! MODEL.md's attitude convention, written once: `q = [q0, q1, q2, q3]`, scalar first,
//! and `C(q)`, the rotation matrix that takes a NED vector into body axes (the report's
//! `C_NED^avion`, §2.1.5.2; the `dcm(q)` of the spec language). The runtime, the compass
//! and a user's code take it from here; the reference and the spec checker keep
//! independent copies on purpose, as oracles.

use crate::Scalar;

/// `C(q)`: NED to body, for a unit `q` (not normalised here).
///
/// ```
/// use estimator_core::frames::{dcm, to_body};
/// // Yaw 90° (q = [cos 45°, 0, 0, sin 45°]): north is the body's −y axis.
/// let h = core::f64::consts::FRAC_1_SQRT_2;
/// let c = dcm([h, 0.0, 0.0, h]);
/// assert!((c[1][0] + 1.0).abs() < 1e-15);
/// let north = to_body([h, 0.0, 0.0, h], [1.0, 0.0, 0.0]);
/// assert!((north[1] + 1.0).abs() < 1e-15 && north[0].abs() < 1e-15);
/// ```
pub fn dcm<T: Scalar>(q: [T; 4]) -> [[T; 3]; 3] {
    let [q0, q1, q2, q3] = q;
    let two = T::ONE + T::ONE;
    [
        [
            q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3,
            two * (q1 * q2 + q0 * q3),
            two * (q1 * q3 - q0 * q2),
        ],
        [
            two * (q1 * q2 - q0 * q3),
            q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3,
            two * (q2 * q3 + q0 * q1),
        ],
        [
            two * (q1 * q3 + q0 * q2),
            two * (q2 * q3 - q0 * q1),
            q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3,
        ],
    ]
}

/// `C(q) v`: a NED vector in body axes.
pub fn to_body<T: Scalar>(q: [T; 4], v: [T; 3]) -> [T; 3] {
    let c = dcm(q);
    core::array::from_fn(|i| c[i][0] * v[0] + c[i][1] * v[1] + c[i][2] * v[2])
}
