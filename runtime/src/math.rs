//! Quaternion and 3-vector helpers in MODEL.md's conventions: `q = [q0, q1, q2, q3]`
//! scalar first, NED to body; `dq/dt = ½ Ω(w) q = ½ q ⊗ [0, w]`; `C(q)` maps NED vectors
//! into body axes.

pub type V3 = [f64; 3];
pub type Quat = [f64; 4];
pub type M3 = [[f64; 3]; 3];

pub const IDENTITY: M3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// Hamilton product `a ⊗ b`.
pub fn quat_mul(a: Quat, b: Quat) -> Quat {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// `exp([0, θ/2])`: the rotation by the vector `theta` (angle `|θ|`, axis `θ/|θ|`).
pub fn quat_exp(theta: V3) -> Quat {
    let angle = norm(theta);
    if angle < 1e-12 {
        return normalize4([1.0, theta[0] / 2.0, theta[1] / 2.0, theta[2] / 2.0]);
    }
    let s = (angle / 2.0).sin() / angle;
    [
        (angle / 2.0).cos(),
        theta[0] * s,
        theta[1] * s,
        theta[2] * s,
    ]
}

pub fn conj(q: Quat) -> Quat {
    [q[0], -q[1], -q[2], -q[3]]
}

pub fn normalize4(q: Quat) -> Quat {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    if n > 0.0 && n.is_finite() {
        [q[0] / n, q[1] / n, q[2] / n, q[3] / n]
    } else {
        [1.0, 0.0, 0.0, 0.0]
    }
}

/// The angle [rad] of the rotation between two attitudes (sign of q ignored).
pub fn attitude_error(a: Quat, b: Quat) -> f64 {
    let (a, b) = (normalize4(a), normalize4(b));
    let d = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]).abs();
    2.0 * d.min(1.0).acos()
}

/// Roll, pitch and yaw [°] of `q` (the 3-2-1 sequence from NED to body; the sign of `q`
/// does not matter).
pub fn euler_deg(q: Quat) -> [f64; 3] {
    let [w, x, y, z] = q;
    let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    [roll, pitch, yaw].map(f64::to_degrees)
}

/// `C(q)` of MODEL.md: NED to body (`estimator_core`'s, the one copy).
pub use estimator_core::frames::dcm;

pub fn mat_vec(m: &M3, v: V3) -> V3 {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

pub fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

pub fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

pub fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `a × b`.
pub fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}

/// `a / |a|` (`a` itself when zero).
pub fn unit(a: V3) -> V3 {
    let n = norm(a);
    if n > 0.0 {
        scale(a, 1.0 / n)
    } else {
        a
    }
}

/// Row-major flattening.
pub fn flat(m: &M3) -> [f64; 9] {
    [
        m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponential_step_matches_the_kinematics_and_dcm_is_ned_to_body() {
        // A quarter turn about body z (yaw 90°): north becomes body -y... and the Euler
        // kinematics ½ Ω(w) q integrated finely agree with the exponential.
        let w = [0.0, 0.0, std::f64::consts::FRAC_PI_2];
        let q = quat_mul([1.0, 0.0, 0.0, 0.0], quat_exp(w));
        let mut e = [1.0, 0.0, 0.0, 0.0];
        let n = 100_000;
        let h = 1.0 / f64::from(n);
        for _ in 0..n {
            let [q0, q1, q2, q3] = e;
            let (p, qq, r) = (w[0], w[1], w[2]);
            let d = [
                -p * q1 - qq * q2 - r * q3,
                p * q0 + r * q2 - qq * q3,
                qq * q0 - r * q1 + p * q3,
                r * q0 + qq * q1 - p * q2,
            ];
            e = normalize4([
                q0 + h / 2.0 * d[0],
                q1 + h / 2.0 * d[1],
                q2 + h / 2.0 * d[2],
                q3 + h / 2.0 * d[3],
            ]);
        }
        assert!(attitude_error(q, e) < 1e-5);
        // Heading east: the north axis is seen at body -y, east at body +x.
        let c = dcm(q);
        let north = mat_vec(&c, [1.0, 0.0, 0.0]);
        let east = mat_vec(&c, [0.0, 1.0, 0.0]);
        assert!(norm(sub(north, [0.0, -1.0, 0.0])) < 1e-12, "{north:?}");
        assert!(norm(sub(east, [1.0, 0.0, 0.0])) < 1e-12, "{east:?}");
    }
}
