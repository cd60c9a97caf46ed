//! Heading-only magnetometer fusion: [`heading`] turns a magnetometer sample into the
//! measured heading `[cos ψ, sin ψ]` of the body x axis, levelled with the filter's
//! current attitude, for a spec measurement declared with `compass = m_ned;` (see the
//! spec language). Its model is the heading of the attitude alone,
//!
//! ```text
//! c = dcm(q);  n = sqrt(c[0,0]² + c[0,1]²);  model = [c[0,0] / n, c[0,1] / n]
//! ```
//!
//! (row 0 of `C(q)` is the body x axis in NED, `(cos θ cos ψ, cos θ sin ψ, −sin θ)`), so
//! its Jacobian has no roll or pitch component: a disturbed field moves the heading only,
//! never the tilt. The 3-axis model `dcm(q) * m_ned` explains a field tilted by a magnet
//! as a tilted vehicle.
//!
//! The measured heading: the field rotated into NED with the current attitude,
//! `m = C(q)ᵀ y`, has the direction `δ` in the horizontal plane where the reference field
//! has `δ₀`; were the attitude right they would agree, and a yaw error shows as their
//! difference, so `ψ = ψ(q) − (δ − δ₀)`. As unit complex numbers (no trigonometry, the
//! same operations in f32 and f64 on every target): `e^{iψ} = e^{iψ(q)} · e^{−iδ} · e^{iδ₀}`.
//! The innovation of the two rows is then `sin(ψ − ψ(q))` along the tangent, which
//! saturates smoothly instead of wrapping at ±180°. Each row's variance is the heading's
//! (rad²): both rows together carry `1/r` of information on `ψ`.

use crate::Scalar;

/// A horizontal part smaller than this fraction of its vector has no usable direction
/// (the field within 0.6° of the vertical, the body x axis pointing straight up or down).
pub const MIN_HORIZONTAL: f64 = 0.01;

/// `(x, y) / |(x, y)|` when the pair is at least [`MIN_HORIZONTAL`] of `scale` (> 0).
fn direction<S: Scalar>(x: S, y: S, scale: S) -> Option<[S; 2]> {
    let n = (x * x + y * y).sqrt();
    let ok = n.is_finite() && scale.is_finite() && n > S::from_f64(MIN_HORIZONTAL) * scale;
    ok.then(|| [x / n, y / n])
}

/// The product of two unit complex numbers `a · b` (`conj` conjugates `b`).
fn mul<S: Scalar>(a: [S; 2], b: [S; 2], conj: bool) -> [S; 2] {
    let b1 = if conj { -b[1] } else { b[1] };
    [a[0] * b[0] - a[1] * b1, a[0] * b1 + a[1] * b[0]]
}

/// The measured heading `[cos ψ, sin ψ]` of the body x axis from the magnetometer sample
/// `field` (body axes, any scale) levelled with the attitude `q` (scalar first, NED to
/// body, any norm), against the reference field `reference` (NED, any scale). `None` when
/// there is no heading to measure: a non-finite value, a field or reference with no
/// horizontal part (see [`MIN_HORIZONTAL`]), a body x axis vertical, or a zero `q`.
pub fn heading<S: Scalar>(q: [S; 4], field: [S; 3], reference: [S; 3]) -> Option<[S; 2]> {
    let [q0, q1, q2, q3] = q;
    let two = S::from_f64(2.0);
    let qq = q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3;
    // Columns 0 and 1 of C(q) (MODEL.md): C(q)ᵀ y needs them, the heading needs c00, c01.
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
    let body_x = direction(c00, c01, qq)?;
    let seen = direction(north, east, norm(field) * qq)?;
    let reference = direction(reference[0], reference[1], norm(reference))?;
    Some(mul(mul(body_x, seen, true), reference, false))
}

#[cfg(test)]
mod tests {
    use super::*;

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

    /// `C(q) v` (NED to body).
    fn to_body(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
        let [q0, q1, q2, q3] = q;
        let c = [
            [
                q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3,
                2.0 * (q1 * q2 + q0 * q3),
                2.0 * (q1 * q3 - q0 * q2),
            ],
            [
                2.0 * (q1 * q2 - q0 * q3),
                q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3,
                2.0 * (q2 * q3 + q0 * q1),
            ],
            [
                2.0 * (q1 * q3 + q0 * q2),
                2.0 * (q2 * q3 - q0 * q1),
                q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3,
            ],
        ];
        core::array::from_fn(|i| c[i][0] * v[0] + c[i][1] * v[1] + c[i][2] * v[2])
    }

    const DIP: f64 = 63.0 * core::f64::consts::PI / 180.0;

    #[test]
    fn the_measured_heading_is_the_true_heading_whatever_the_estimated_yaw() {
        // A field with a declination of 10°, the vehicle at yaw 40°, pitch 20°, roll −30°;
        // the filter's attitude has the right tilt and yaw errors of 0°, 25°, −170°.
        let decl = 10f64.to_radians();
        let m = [DIP.cos() * decl.cos(), DIP.cos() * decl.sin(), DIP.sin()];
        let (yaw, pitch, roll) = (40f64.to_radians(), 20f64.to_radians(), -30f64.to_radians());
        let y = to_body(euler(yaw, pitch, roll), m);
        for err in [0.0, 25.0, -170.0] {
            let q = euler(yaw + f64::to_radians(err), pitch, roll);
            let z = heading(q, y, m).expect("a heading");
            assert!((z[0] - yaw.cos()).abs() < 1e-12, "{err}: {z:?}");
            assert!((z[1] - yaw.sin()).abs() < 1e-12, "{err}: {z:?}");
        }
        // Any scale of the quaternion, the field and the reference.
        let q = euler(yaw, pitch, roll).map(|v| 3.0 * v);
        let z = heading(q, y.map(|v| 5e-5 * v), m.map(|v| 2.0 * v)).expect("a heading");
        assert!((z[0] - yaw.cos()).abs() < 1e-12 && (z[1] - yaw.sin()).abs() < 1e-12);
        // In f32 too.
        let qf = euler(yaw, pitch, roll).map(|v| v as f32);
        let zf = heading(qf, y.map(|v| v as f32), m.map(|v| v as f32)).expect("f32");
        assert!((f64::from(zf[0]) - yaw.cos()).abs() < 1e-5);
    }

    #[test]
    fn no_heading_without_a_horizontal_part_or_with_bad_numbers() {
        let level = [1.0, 0.0, 0.0, 0.0];
        let m = [DIP.cos(), 0.0, DIP.sin()];
        let cases: [([f64; 4], [f64; 3], [f64; 3]); 6] = [
            (level, [0.0, 0.0, 1.0], m),                      // a vertical field
            (level, to_body(level, m), [0.0, 0.0, 1.0]),      // a vertical reference
            (euler(0.0, 1.5707963, 0.0), [1.0, 0.0, 0.0], m), // nose straight up
            ([0.0; 4], to_body(level, m), m),                 // a zero quaternion
            (level, [f64::NAN, 0.0, 0.0], m),                 // a missing axis
            (level, [f64::INFINITY, 0.0, 0.0], m),            // an absurd value
        ];
        for (q, y, r) in cases {
            assert_eq!(heading(q, y, r), None, "{q:?} {y:?} {r:?}");
        }
    }
}
