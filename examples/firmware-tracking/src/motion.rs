//! A simulated body for the filter to track: it turns in place (a slow tumble about all
//! three axes) and its sensors read what the spec's measurement models predict, plus a
//! constant gyro bias and white noise from a fixed-seed generator, so every run is the
//! same. `no_std`: the arithmetic is `libm`'s.

/// Gravity [m/s²], as the spec's `g0`.
const G0: f64 = 9.81;
/// The gyro bias the filter has to find [rad/s].
pub const GYRO_BIAS: [f64; 3] = [0.02, -0.01, 0.015];
/// Standard deviations of the sensor noises: gyro [rad/s], accelerometer [m/s²],
/// magnetometer (unit field), GPS position [m] and velocity [m/s].
const SIGMA: Sigma = Sigma {
    gyro: 0.01,
    accel: 0.1,
    mag: 0.03,
    gps_pos: 2.0,
    gps_vel: 0.2,
};

struct Sigma {
    gyro: f64,
    accel: f64,
    mag: f64,
    gps_pos: f64,
    gps_vel: f64,
}

/// The body: time, true attitude (NED to body, scalar first) and the noise generator.
pub struct Body {
    t: f64,
    q: [f64; 4],
    rng: u64,
}

impl Body {
    /// The body at `t = 0`, 40° of heading and 10° of roll away from the filter's initial
    /// attitude (the identity); `seed` picks the noise.
    pub fn new(seed: u64) -> Self {
        let heading = axis_angle([0.0, 0.0, 1.0], 40f64.to_radians());
        let roll = axis_angle([1.0, 0.0, 0.0], 10f64.to_radians());
        Body {
            t: 0.0,
            q: mul(heading, roll),
            rng: seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1,
        }
    }

    /// The true body rates at the current time [rad/s].
    pub fn rate(&self) -> [f64; 3] {
        let t = self.t;
        [
            0.4 * libm::sin(0.7 * t),
            0.3 * libm::sin(0.5 * t + 1.0),
            0.25 + 0.2 * libm::cos(0.3 * t),
        ]
    }

    /// Moves the body on by `dt` seconds (in ten exact rotation steps).
    pub fn advance(&mut self, dt: f64) {
        const SUBSTEPS: u32 = 10;
        let h = dt / f64::from(SUBSTEPS);
        for _ in 0..SUBSTEPS {
            let w = self.rate();
            let angle = libm::sqrt(dot(w, w)) * h;
            if angle > 0.0 {
                let axis = w.map(|c| c * h / angle);
                // dq/dt = ½ q ⊗ (0, w), the spec's `omega(w) * q`.
                self.q = normalized(mul(self.q, axis_angle(axis, angle)));
            }
            self.t += h;
        }
    }

    pub fn gyro(&mut self) -> [f64; 3] {
        let w = self.rate();
        let n = self.noise3(SIGMA.gyro);
        [0, 1, 2].map(|i| w[i] + GYRO_BIAS[i] + n[i])
    }

    pub fn accel(&mut self) -> [f64; 3] {
        // At rest: the specific force is −g, seen in body axes.
        self.in_body([0.0, 0.0, -G0], SIGMA.accel)
    }

    pub fn mag(&mut self) -> [f64; 3] {
        let dip = 63.0f64.to_radians();
        self.in_body([libm::cos(dip), 0.0, libm::sin(dip)], SIGMA.mag)
    }

    /// GPS position in NED: the body stays at the origin.
    pub fn gps_pos(&mut self) -> [f64; 3] {
        self.noise3(SIGMA.gps_pos)
    }

    /// GPS velocity in NED: the body does not move.
    pub fn gps_vel(&mut self) -> [f64; 3] {
        self.noise3(SIGMA.gps_vel)
    }

    /// The angle between an estimated attitude and the true one [degrees].
    pub fn attitude_error_deg(&self, estimate: [f64; 4]) -> f64 {
        let [q0, q1, q2, q3] = self.q;
        let d = mul([q0, -q1, -q2, -q3], normalized(estimate));
        let v = libm::sqrt(d[1] * d[1] + d[2] * d[2] + d[3] * d[3]);
        (2.0 * libm::atan2(v, libm::fabs(d[0]))).to_degrees()
    }

    /// A NED vector in body axes (the spec's `dcm(q) * v`), plus noise.
    fn in_body(&mut self, v: [f64; 3], sigma: f64) -> [f64; 3] {
        let b = dcm(self.q, v);
        let n = self.noise3(sigma);
        [0, 1, 2].map(|i| b[i] + n[i])
    }

    fn noise3(&mut self, sigma: f64) -> [f64; 3] {
        [0; 3].map(|_| sigma * self.gaussian())
    }

    /// A standard normal deviate, near enough: the sum of 12 uniforms, less 6.
    fn gaussian(&mut self) -> f64 {
        (0..12).map(|_| self.uniform()).sum::<f64>() - 6.0
    }

    /// Uniform in [0, 1) from xorshift64*.
    fn uniform(&mut self) -> f64 {
        self.rng ^= self.rng >> 12;
        self.rng ^= self.rng << 25;
        self.rng ^= self.rng >> 27;
        let bits = self.rng.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11;
        bits as f64 / (1u64 << 53) as f64
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The Hamilton product `a ⊗ b`.
fn mul([a0, a1, a2, a3]: [f64; 4], [b0, b1, b2, b3]: [f64; 4]) -> [f64; 4] {
    [
        a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
        a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
        a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
        a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0,
    ]
}

/// The rotation by `angle` about the unit vector `axis`.
fn axis_angle(axis: [f64; 3], angle: f64) -> [f64; 4] {
    let (s, c) = (libm::sin(angle / 2.0), libm::cos(angle / 2.0));
    [c, axis[0] * s, axis[1] * s, axis[2] * s]
}

fn normalized(q: [f64; 4]) -> [f64; 4] {
    let n = libm::sqrt(q.iter().map(|c| c * c).sum());
    q.map(|c| c / n)
}

/// `dcm(q) * v`: NED to body, as the spec's `dcm`.
fn dcm([q0, q1, q2, q3]: [f64; 4], [x, y, z]: [f64; 3]) -> [f64; 3] {
    let (s0, s1, s2, s3) = (q0 * q0, q1 * q1, q2 * q2, q3 * q3);
    [
        (s0 + s1 - s2 - s3) * x + 2.0 * (q1 * q2 + q0 * q3) * y + 2.0 * (q1 * q3 - q0 * q2) * z,
        2.0 * (q1 * q2 - q0 * q3) * x + (s0 - s1 + s2 - s3) * y + 2.0 * (q2 * q3 + q0 * q1) * z,
        2.0 * (q1 * q3 + q0 * q2) * x + 2.0 * (q2 * q3 - q0 * q1) * y + (s0 - s1 - s2 + s3) * z,
    ]
}
