//! Heading-only magnetometer fusion: [`heading_error`] turns a magnetometer sample into
//! the yaw error it measures, for a spec measurement declared with `compass = m_ned;`
//! (see the spec language): the field rotated into NED with the attitude `q̂` the filter
//! has now, `m = C(q̂)ᵀ y`, points in the horizontal plane at `δ` where the reference
//! field points at `δ₀`; were `q̂` right they would agree, and a yaw error shows as their
//! difference: the true attitude is `q̂` turned about the vertical by `δ₀ − δ`. The
//! measured value is `sin(δ₀ − δ)` (no trigonometry: the cross product of the two unit
//! horizontal directions, the same operations in f32 and f64 on every target), which
//! saturates smoothly instead of wrapping at ±180°.
//!
//! Its model, in the spec, is the yaw of the attitude state relative to `q̂` (an input
//! the run loop sets to the current estimate before each sample):
//!
//! ```text
//! input q_hat: quat;
//! measurement mag: scalar {
//!     let r = transpose(dcm(q)) * dcm(q_hat);   // NED to NED: q̂'s body axes to q's
//!     model = (r[1, 0] - r[0, 1]) / 2;          // sin of the turn about the vertical
//!     compass = m_ned;
//!     …
//! }
//! ```
//!
//! At `q = q̂` the model is 0 and its Jacobian is exactly a turn about the NED vertical,
//! whatever the attitude (no gimbal lock, unlike the yaw angle of a body axis, whose
//! Jacobian takes `tan θ` of tilt at a pitch θ): a disturbed field moves the heading
//! only, never roll and pitch. The 3-axis model `dcm(q) * m_ned` explains a field turned
//! by a magnet as a tilted vehicle. The variance is the heading's (rad²).

use crate::Scalar;

/// A horizontal part smaller than this fraction of its vector has no usable direction
/// (the field within 0.6° of the vertical).
pub const MIN_HORIZONTAL: f64 = 0.01;

/// `(x, y) / |(x, y)|` when the pair is at least [`MIN_HORIZONTAL`] of `scale` (> 0).
fn direction<S: Scalar>(x: S, y: S, scale: S) -> Option<[S; 2]> {
    let n = (x * x + y * y).sqrt();
    let ok = n.is_finite() && scale.is_finite() && n > S::from_f64(MIN_HORIZONTAL) * scale;
    ok.then(|| [x / n, y / n])
}

/// The yaw error `sin(δ₀ − δ)` the magnetometer sample `field` (body axes, any scale)
/// measures for the attitude `q` (scalar first, NED to body, any norm): the sine of the
/// turn about the NED vertical that brings `q` to the attitude the field says, against
/// the reference field `reference` (NED, any scale). `None` when there is no heading to
/// measure: a non-finite value, a field or a reference with no horizontal part (see
/// [`MIN_HORIZONTAL`]), or a zero `q`.
pub fn heading_error<S: Scalar>(q: [S; 4], field: [S; 3], reference: [S; 3]) -> Option<S> {
    let [q0, q1, q2, q3] = q;
    let two = S::from_f64(2.0);
    let qq = q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3;
    // Columns 0 and 1 of C(q) (MODEL.md): the north and east components of C(q)ᵀ y.
    let c00 = q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3;
    let c01 = two * (q1 * q2 + q0 * q3);
    let c10 = two * (q1 * q2 - q0 * q3);
    let c11 = q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3;
    let c20 = two * (q1 * q3 + q0 * q2);
    let c21 = two * (q2 * q3 - q0 * q1);
    let [y0, y1, y2] = field;
    let north = c00 * y0 + c10 * y1 + c20 * y2;
    let east = c01 * y0 + c11 * y1 + c21 * y2;
    let norm = |v: [S; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let seen = direction(north, east, norm(field) * qq)?;
    let want = direction(reference[0], reference[1], norm(reference))?;
    Some(seen[0] * want[1] - seen[1] * want[0])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::to_body;

    /// The quaternion of yaw ψ, pitch θ, roll φ (ZYX), scalar first, NED to body.
    fn euler(yaw: f64, pitch: f64, roll: f64) -> [f64; 4] {
        let (cy, sy) = ((yaw / 2.0).cos(), (yaw / 2.0).sin());
        let (cp, sp) = ((pitch / 2.0).cos(), (pitch / 2.0).sin());
        let (cr, sr) = ((roll / 2.0).cos(), (roll / 2.0).sin());
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    }

    const DIP: f64 = 63.0 * core::f64::consts::PI / 180.0;

    #[test]
    fn the_measured_error_is_the_sine_of_the_yaw_error_whatever_the_tilt() {
        // A field with a declination of 10°, the vehicle at yaw 40°, pitch 80° (near the
        // vertical), roll −30°; the filter's attitude has the right tilt and yaw errors of
        // 0°, 25°, −170°: the error measured is the sine of minus the yaw error.
        let decl = 10f64.to_radians();
        let m = [DIP.cos() * decl.cos(), DIP.cos() * decl.sin(), DIP.sin()];
        let (yaw, pitch, roll) = (40f64.to_radians(), 80f64.to_radians(), -30f64.to_radians());
        let y = to_body(euler(yaw, pitch, roll), m);
        for err in [0.0, 25.0, -170.0] {
            let q = euler(yaw + f64::to_radians(err), pitch, roll);
            let z = heading_error(q, y, m).expect("a heading");
            assert!((z + f64::to_radians(err).sin()).abs() < 1e-12, "{err}: {z}");
        }
        // Any scale of the quaternion, the field and the reference.
        let q = euler(yaw + 0.3, pitch, roll).map(|v| 3.0 * v);
        let z = heading_error(q, y.map(|v| 5e-5 * v), m.map(|v| 2.0 * v)).expect("a heading");
        assert!((z + 0.3f64.sin()).abs() < 1e-12, "{z}");
        // In f32 too.
        let qf = euler(yaw + 0.3, pitch, roll).map(|v| v as f32);
        let zf = heading_error(qf, y.map(|v| v as f32), m.map(|v| v as f32)).expect("f32");
        assert!((f64::from(zf) + 0.3f64.sin()).abs() < 1e-5, "{zf}");
    }

    #[test]
    fn no_heading_without_a_horizontal_field_or_with_bad_numbers() {
        let level = [1.0, 0.0, 0.0, 0.0];
        let m = [DIP.cos(), 0.0, DIP.sin()];
        let cases: [([f64; 4], [f64; 3], [f64; 3]); 5] = [
            (level, [0.0, 0.0, 1.0], m),                 // a vertical field
            (level, to_body(level, m), [0.0, 0.0, 1.0]), // a vertical reference
            ([0.0; 4], to_body(level, m), m),            // a zero quaternion
            (level, [f64::NAN, 0.0, 0.0], m),            // a missing axis
            (level, [f64::INFINITY, 0.0, 0.0], m),       // an absurd value
        ];
        for (q, y, r) in cases {
            assert_eq!(heading_error(q, y, r), None, "{q:?} {y:?} {r:?}");
        }
        // Nose straight up: the field still has a heading (no gimbal lock).
        let up = euler(0.3, core::f64::consts::FRAC_PI_2, 0.0);
        let z = heading_error(
            euler(0.0, core::f64::consts::FRAC_PI_2, 0.0),
            to_body(up, m),
            m,
        )
        .expect("a heading");
        assert!((z - 0.3f64.sin()).abs() < 1e-6, "{z}");
    }
}
