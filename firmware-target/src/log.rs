//! The sensor log the firmware replays: 20 s of the report's box motion, synthesised at
//! compile time and stored in flash.
//!
//! The same file is compiled into the host test (`tests/tests/firmware_qemu.rs` includes it
//! with `#[path]`), so the firmware and the host replay bit-identical samples. Everything is
//! a `const fn` over `f32` (IEEE-754 arithmetic is exact and identical in const evaluation,
//! on the host and on the Cortex-M4F), with no `libm`: sine and cosine are short polynomials,
//! the noise comes from a xorshift generator.
//!
//! The motion (chapter 3 of the report, one pass): 2 s at rest, then eight full turns of
//! 2 s each about the body axes x, x, y, y, z, z, (1, 1, −1)/√3 and (1, −1, −1)/√3, then
//! 2 s at rest. Each turn follows the smooth profile θ(τ) = 2π(10τ³ − 15τ⁴ + 6τ⁵), so the
//! rate is zero at both ends and peaks at 5.9 rad/s. The box stays in place (`a = 0`).
//!
//! Rates (MODEL.md): gyro and accelerometer every 40 ms; the magnetometer every
//! 140 ms ± 5 ms (jitter from the generator), not synchronous: a magnetometer sample is
//! fused at the first 40 ms tick at or after its arrival, with the field seen at that tick;
//! GPS position and velocity once a second (without GPS the acceleration state and the
//! tilt trade off against each other in the accelerometer model, and neither settles).
//! Sensor errors: a constant gyro bias, white noise of the spec's variances (gyro 1e-4,
//! accelerometer 0.01, magnetometer 1e-3, GPS position 4, velocity 0.04), approximately
//! Gaussian (sum of four uniforms).

/// Number of 40 ms ticks in the log (20 s).
pub const TICKS: usize = 500;
/// The IMU period [s].
pub const TE: f32 = 0.04;
/// Gravity [m/s²] (the spec's `g0`).
pub const G0: f32 = 9.81;
/// The normalised Earth field in NED (the spec's `m_ned`, dip 63°), rounded to f32.
pub const M_NED: [f32; 3] = [0.453_990_5, 0.0, 0.891_006_5];
/// The gyro bias the log carries [rad/s].
pub const GYRO_BIAS: [f32; 3] = [0.02, -0.01, 0.015];
/// Noise standard deviations: gyro [rad/s], accelerometer [m/s²], magnetometer [1], GPS
/// position [m], GPS velocity [m/s].
pub const SIGMA: [f32; 5] = [0.01, 0.1, 0.031_622_78, 2.0, 0.2];
/// Ticks between GPS fixes (1 s).
pub const GPS_EVERY: usize = 25;
/// The true initial attitude: 0.3 rad of heading (the filter starts at identity).
pub const Q_START: [f32; 4] = {
    let (s, c) = sin_cos(0.15);
    [c, 0.0, 0.0, s]
};

/// One 40 ms tick of the log.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Gyro reading [rad/s] (body rates plus bias plus noise).
    pub gyro: [f32; 3],
    /// Accelerometer reading [m/s²] (specific force in body axes plus noise).
    pub accel: [f32; 3],
    /// Magnetometer reading (normalised field in body axes plus noise); meaningful only
    /// when `mag_due`.
    pub mag: [f32; 3],
    /// A magnetometer sample arrived during this tick.
    pub mag_due: bool,
    /// GPS position [m, NED] (the box stays at the origin) plus noise; when `gps_due`.
    pub gps_pos: [f32; 3],
    /// GPS velocity [m/s, NED] plus noise; when `gps_due`.
    pub gps_vel: [f32; 3],
    /// A GPS fix arrived during this tick.
    pub gps_due: bool,
    /// The true attitude at this tick (for the host's sanity checks; not fed to the filter).
    pub q_true: [f32; 4],
}

/// The log, computed at compile time.
pub static LOG: [Sample; TICKS] = synthesise();

/// Ticks of rest before the first turn and after the last one.
const REST: usize = 50;
/// Ticks per turn (2 s).
const TURN: usize = 50;
/// 1/√3, for the two diagonal axes.
const R3: f32 = 0.577_350_26;
/// The turn axes, in body axes.
const AXES: [[f32; 3]; 8] = [
    [1.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.0, 0.0, 1.0],
    [R3, R3, -R3],
    [R3, -R3, -R3],
];
const PI: f32 = core::f32::consts::PI;
const TAU: f32 = core::f32::consts::TAU;

/// The log: truth, then sensor readings with noise, tick by tick (tick k at t = k·Te).
const fn synthesise() -> [Sample; TICKS] {
    let zero = Sample {
        gyro: [0.0; 3],
        accel: [0.0; 3],
        mag: [0.0; 3],
        mag_due: false,
        gps_pos: [0.0; 3],
        gps_vel: [0.0; 3],
        gps_due: false,
        q_true: [1.0, 0.0, 0.0, 0.0],
    };
    let mut log = [zero; TICKS];
    let mut rng = 0x2545_f491_u32;
    // Arrival time of the next magnetometer sample, in ms (integers keep it exact).
    let mut next_mag_ms: u32 = 140;
    let mut k = 0;
    while k < TICKS {
        let tick = k + 1;
        let (q, w) = truth(tick);
        let mut gyro = [0.0; 3];
        let mut i = 0;
        while i < 3 {
            let n;
            (n, rng) = gauss(rng);
            gyro[i] = w[i] + GYRO_BIAS[i] + SIGMA[0] * n;
            i += 1;
        }
        // Specific force with a = 0: C(q) (0 − g) = −g0 · third column of C(q).
        let c = dcm(q);
        let mut accel = [0.0; 3];
        let mut mag = [0.0; 3];
        i = 0;
        while i < 3 {
            let n;
            (n, rng) = gauss(rng);
            accel[i] = -G0 * c[i][2] + SIGMA[1] * n;
            let field = c[i][0] * M_NED[0] + c[i][1] * M_NED[1] + c[i][2] * M_NED[2];
            let n;
            (n, rng) = gauss(rng);
            mag[i] = field + SIGMA[2] * n;
            i += 1;
        }
        let now_ms = 40 * tick as u32;
        let mag_due = next_mag_ms <= now_ms;
        if mag_due {
            let u;
            (u, rng) = xorshift(rng);
            // 140 ms ± 5 ms.
            next_mag_ms += 135 + u % 11;
        }
        let gps_due = tick % GPS_EVERY == 0;
        let mut gps_pos = [0.0; 3];
        let mut gps_vel = [0.0; 3];
        i = 0;
        while gps_due && i < 3 {
            let n;
            (n, rng) = gauss(rng);
            gps_pos[i] = SIGMA[3] * n;
            let n;
            (n, rng) = gauss(rng);
            gps_vel[i] = SIGMA[4] * n;
            i += 1;
        }
        log[k] = Sample {
            gyro,
            accel,
            mag,
            mag_due,
            gps_pos,
            gps_vel,
            gps_due,
            q_true: q,
        };
        k += 1;
    }
    log
}

/// True attitude and body rates at tick `tick` (t = tick·Te).
const fn truth(tick: usize) -> ([f32; 4], [f32; 3]) {
    let mut q = Q_START;
    let mut turn = 0;
    while turn < AXES.len() {
        let start = REST + turn * TURN;
        if tick <= start {
            return (q, [0.0; 3]);
        }
        let axis = AXES[turn];
        if tick < start + TURN {
            let tau = (tick - start) as f32 / TURN as f32;
            let angle = TAU * smootherstep(tau);
            let rate = TAU * bump(tau) / (TURN as f32 * TE);
            let w = [axis[0] * rate, axis[1] * rate, axis[2] * rate];
            return (mul_axis_angle(q, axis, angle), w);
        }
        // A full turn brings the attitude back, with the quaternion's sign flipped (θ/2 = π):
        // take −q exactly, so the true quaternion stays continuous like the filter's.
        q = [-q[0], -q[1], -q[2], -q[3]];
        turn += 1;
    }
    (q, [0.0; 3])
}

/// θ(τ)/2π for the turn profile: 10τ³ − 15τ⁴ + 6τ⁵.
const fn smootherstep(t: f32) -> f32 {
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

/// dθ/dτ / 2π: 30τ²(1 − τ)².
const fn bump(t: f32) -> f32 {
    let u = t * (1.0 - t);
    30.0 * u * u
}

/// `q ⊗ [cos(θ/2), sin(θ/2)·axis]` (Hamilton product, scalar first): a rotation about a
/// body axis, which is what `q̇ = ½ Ω(w) q` gives for body rates along a fixed axis.
const fn mul_axis_angle(q: [f32; 4], axis: [f32; 3], angle: f32) -> [f32; 4] {
    let (s, c) = sin_cos(angle / 2.0);
    let r = [c, s * axis[0], s * axis[1], s * axis[2]];
    [
        q[0] * r[0] - q[1] * r[1] - q[2] * r[2] - q[3] * r[3],
        q[0] * r[1] + q[1] * r[0] + q[2] * r[3] - q[3] * r[2],
        q[0] * r[2] - q[1] * r[3] + q[2] * r[0] + q[3] * r[1],
        q[0] * r[3] + q[1] * r[2] - q[2] * r[1] + q[3] * r[0],
    ]
}

/// C(q) of MODEL.md: rotates a NED vector into body axes.
const fn dcm(q: [f32; 4]) -> [[f32; 3]; 3] {
    let [q0, q1, q2, q3] = q;
    [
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
    ]
}

/// `(sin x, cos x)` for `x` in [0, π] (all this file needs): reduced to [0, π/2] by
/// symmetry, then Taylor polynomials to x¹³ / x¹⁴ (error below 1e-8 there).
pub const fn sin_cos(x: f32) -> (f32, f32) {
    let (y, flip) = if x > PI / 2.0 {
        (PI - x, true)
    } else {
        (x, false)
    };
    let y2 = y * y;
    let mut s = 1.0;
    let mut c = 1.0;
    // Horner from the highest term: sin = y(1 − y²/6(1 − y²/20(1 − …))), cos alike.
    let mut n = 7;
    while n > 0 {
        let a = (2 * n) as f32;
        s = 1.0 - y2 / (a * (a + 1.0)) * s;
        c = 1.0 - y2 / (a * (a - 1.0)) * c;
        n -= 1;
    }
    let s = y * s;
    if flip {
        (s, -c)
    } else {
        (s, c)
    }
}

/// One step of xorshift32: `(output, next state)`.
const fn xorshift(mut s: u32) -> (u32, u32) {
    s ^= s << 13;
    s ^= s >> 17;
    s ^= s << 5;
    (s, s)
}

/// A zero-mean, unit-variance, approximately Gaussian draw: the sum of four uniforms on
/// [−½, ½) has variance 1/3, scaled by √3.
const fn gauss(mut s: u32) -> (f32, u32) {
    let mut sum = 0.0;
    let mut i = 0;
    while i < 4 {
        let u;
        (u, s) = xorshift(s);
        sum += (u >> 8) as f32 / 16_777_216.0 - 0.5;
        i += 1;
    }
    (sum * 1.732_050_8, s)
}
