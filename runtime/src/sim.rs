//! The artificial data generator (the report's `Artificial_data.m`): concatenable motion
//! profiles, the truth integrated at a fine internal step with the exact quaternion
//! exponential (not the filters' Euler step), and sensors with gain/misalignment matrices,
//! biases, random-walk bias drift and white noise, at the report's rates (gyro and
//! accelerometer every 40 ms, magnetometer every 140 ms ± 5 ms, GPS at 1 Hz with a delay),
//! or an IMU up to 1 kHz with the same noise density ([`Sensors::at_imu_rate`]), and a
//! magnetic disturbance fixed in the world ([`Disturbance`]).
//! Seeded: the same profile, sensors and seed give the same files.

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

use crate::log::{SensorLog, Table};
use crate::math::{
    add, dcm, flat, mat_vec, normalize4, quat_exp, quat_mul, scale, sub, unit, Quat, IDENTITY, M3,
    V3,
};

/// One segment of a motion profile. Every segment starts and ends at rest in rate.
#[derive(Clone, Debug, PartialEq)]
pub enum Motion {
    /// No rotation, no translation.
    Rest { duration: f64 },
    /// `turns` full turns about a body `axis`, rate `Ω(1 − cos 2πτ/D)` (smooth, zero at
    /// both ends).
    Rotate { axis: V3, turns: f64, duration: f64 },
    /// A random smooth 3-D flight: body rates and NED displacement as sums of sinusoids
    /// that vanish (with their rates) at both ends; the vehicle comes back where it began.
    Flight { duration: f64, seed: u64 },
}

impl Motion {
    pub fn duration(&self) -> f64 {
        match self {
            Motion::Rest { duration }
            | Motion::Rotate { duration, .. }
            | Motion::Flight { duration, .. } => *duration,
        }
    }
}

/// Seconds per turn of the box profile: a hand-turned box, peak rate 2·360°/10 s = 72°/s.
/// The filters' Euler step of the attitude lags the truth by about `Te/2 · |w|` while
/// turning, so the attitude error grows with the rate (4 s per turn roughly doubles it).
pub const BOX_TURN_SECONDS: f64 = 10.0;

/// The report's box profile: two turns about x, two about y, two about z, one about
/// (1,1,−1), one about (1,−1,−1), all `repeats` times, [`BOX_TURN_SECONDS`] per turn,
/// 1 s rest between.
pub fn box_profile(repeats: usize) -> Vec<Motion> {
    let mut p = vec![Motion::Rest { duration: 2.0 }];
    for _ in 0..repeats {
        for (axis, turns) in [
            ([1.0, 0.0, 0.0], 2.0),
            ([0.0, 1.0, 0.0], 2.0),
            ([0.0, 0.0, 1.0], 2.0),
            ([1.0, 1.0, -1.0], 1.0),
            ([1.0, -1.0, -1.0], 1.0),
        ] {
            p.push(Motion::Rotate {
                axis,
                turns,
                duration: BOX_TURN_SECONDS * turns,
            });
            p.push(Motion::Rest { duration: 1.0 });
        }
    }
    p
}

/// The longest simulation [s]: one hour (90,001 IMU ticks, a 17 MB log and a 40 MB
/// truth file); longer profiles are refused before anything is generated.
pub const MAX_DURATION: f64 = 3600.0;

/// The duration of one `box` repeat [s].
fn box_repeat_seconds() -> f64 {
    box_profile(1).iter().map(Motion::duration).sum::<f64>() - 2.0
}

/// Refuses a profile longer than [`MAX_DURATION`].
fn check_duration(total: f64, what: &str) -> Result<(), String> {
    if total <= MAX_DURATION {
        Ok(())
    } else {
        Err(format!(
            "{what}: the profile lasts {} s; the simulator's limit is {MAX_DURATION:.0} s \
             (one hour)",
            crate::text::num(total)
        ))
    }
}

/// Parses a profile: segments joined by `+`, each `rest[:SECONDS]`, `box[:REPEATS]`,
/// `flight[:SECONDS]`, `spin[:x|y|z]` (10 turns about one axis, 40 s, a poor motion),
/// `yaw[:SECONDS]` (a slow yaw oscillation, level). `seed` seeds the flights.
pub fn parse_profile(text: &str, seed: u64) -> Result<Vec<Motion>, String> {
    let mut out = Vec::new();
    let mut total = 0.0;
    for (k, part) in text.split('+').enumerate() {
        let before = out.len();
        let (name, arg) = match part.split_once(':') {
            Some((n, a)) => (n.trim(), Some(a.trim())),
            None => (part.trim(), None),
        };
        let seconds = |default: f64| -> Result<f64, String> {
            match arg {
                None => Ok(default),
                Some(a) => match a.parse::<f64>() {
                    Ok(v) if v > 0.0 && v.is_finite() => Ok(v),
                    _ => Err(format!("`{part}`: `{a}` is not a positive duration")),
                },
            }
        };
        match name {
            "rest" => out.push(Motion::Rest {
                duration: seconds(10.0)?,
            }),
            "box" => {
                let n = match arg {
                    None => 2,
                    Some(a) => a
                        .parse::<usize>()
                        .ok()
                        .filter(|&n| n > 0)
                        .ok_or_else(|| format!("`{part}`: `{a}` is not a repeat count"))?,
                };
                // Checked before the segments are built (a huge count must not allocate).
                check_duration(total + 2.0 + n as f64 * box_repeat_seconds(), part)?;
                out.extend(box_profile(n));
            }
            "flight" => out.push(Motion::Flight {
                duration: seconds(60.0)?,
                seed: seed.wrapping_add(k as u64),
            }),
            "spin" => {
                let axis = match arg.unwrap_or("z") {
                    "x" => [1.0, 0.0, 0.0],
                    "y" => [0.0, 1.0, 0.0],
                    "z" => [0.0, 0.0, 1.0],
                    a => return Err(format!("`{part}`: axis `{a}` is not x, y or z")),
                };
                out.push(Motion::Rotate {
                    axis,
                    turns: 10.0,
                    duration: 40.0,
                });
            }
            _ => {
                return Err(format!(
                    "unknown profile `{name}` (rest, box, flight, spin; join with +)"
                ))
            }
        }
        total += out[before..].iter().map(Motion::duration).sum::<f64>();
        check_duration(total, part)?;
    }
    Ok(out)
}

/// A three-axis sensor: `y = S · u + bias + noise`, the bias a random walk.
#[derive(Clone, Debug, PartialEq)]
pub struct Triad {
    /// Gain and misalignment matrix `S = K + L`.
    pub s: M3,
    /// Initial bias.
    pub bias: V3,
    /// Bias random-walk density [unit/√s].
    pub bias_walk: f64,
    /// White-noise standard deviation per axis.
    pub noise: f64,
}

impl Triad {
    pub fn ideal(noise: f64) -> Self {
        Triad {
            s: IDENTITY,
            bias: [0.0; 3],
            bias_walk: 0.0,
            noise,
        }
    }
}

/// A magnetic disturbance fixed in the world (a steel structure, a magnet on the bench):
/// `field` (NED, in units of the calibrated field) added to the Earth's between `from`
/// and `to` seconds, ramped in and out over [`Disturbance::RAMP`] seconds.
#[derive(Clone, Debug, PartialEq)]
pub struct Disturbance {
    pub field: V3,
    pub from: f64,
    pub to: f64,
}

impl Disturbance {
    /// Seconds over which the disturbance comes and goes.
    pub const RAMP: f64 = 2.0;

    /// The field added at `t`.
    pub fn at(&self, t: f64) -> V3 {
        let up = ((t - self.from) / Self::RAMP).clamp(0.0, 1.0);
        let down = ((self.to - t) / Self::RAMP).clamp(0.0, 1.0);
        scale(self.field, up.min(down))
    }
}

/// The sensors and the world: what the generator writes and how.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensors {
    /// IMU period [s] (gyro and accelerometer together).
    pub imu_period: f64,
    pub gyro: Triad,
    pub accel: Triad,
    /// Magnetometer: `S · C(q) m + bias` (ideal after sphere calibration).
    pub mag: Triad,
    pub mag_period: f64,
    /// Uniform jitter of each magnetometer period, ±.
    pub mag_jitter: f64,
    pub gps_period: f64,
    /// GPS latency: a fix of the state at `t` arrives at `t + delay`.
    pub gps_delay: f64,
    pub gps_pos_noise: f64,
    pub gps_vel_noise: f64,
    pub g0: f64,
    /// Earth field in NED (the filters' `m_ned`; norm 1 after calibration).
    pub m_ned: V3,
    /// Internal truth step [s]; the IMU period must be a whole number of them.
    pub fine_step: f64,
    /// A field added to the Earth's in the world frame, seen by the magnetometer only.
    pub mag_disturbance: Option<Disturbance>,
}

/// The reference IMU rate of the default sensors [Hz] (the report's 40 ms).
pub const REFERENCE_IMU_RATE: f64 = 25.0;

/// The highest IMU rate the generator samples at [Hz] (one sample per fine step).
pub const MAX_IMU_RATE: f64 = 1000.0;

impl Sensors {
    /// The same sensors sampled at `hz`: the gyro and accelerometer keep their noise
    /// density, so their white noise per sample grows as `√(hz / old rate)` (a sensor
    /// sampled ten times faster, its bandwidth widened in proportion, is √10 times noisier
    /// per sample; the mean of its ten samples over 40 ms is the 25 Hz sample again). The
    /// rate must divide [`MAX_IMU_RATE`] (the IMU period a whole number of 1 ms steps).
    pub fn at_imu_rate(mut self, hz: f64) -> Result<Self, String> {
        let steps = (1.0 / (hz * self.fine_step)).round();
        let ok = hz.is_finite()
            && hz > 0.0
            && steps >= 1.0
            && (steps * self.fine_step * hz - 1.0).abs() < 1e-9;
        if !ok {
            return Err(format!(
                "an IMU rate of {} Hz: expected {} Hz divided by a whole number (1000, 500, \
                 250, 200, 125, 100, 50, 40, 25, …)",
                crate::text::num(hz),
                crate::text::num(MAX_IMU_RATE)
            ));
        }
        let period = steps * self.fine_step;
        let grow = (self.imu_period / period).sqrt();
        self.gyro.noise *= grow;
        self.accel.noise *= grow;
        self.imu_period = period;
        Ok(self)
    }

    /// The default sensors with a magnetic disturbance (`estc simulate --sensors
    /// disturbed`): half the Earth's field, east and up, from 30 s to 60 s — it turns the
    /// field's direction by 30° (its heading by 41°, its dip from 63° to 44°).
    pub fn disturbed() -> Self {
        Sensors {
            mag_disturbance: Some(Disturbance {
                field: [0.0, 0.4, -0.3],
                from: 30.0,
                to: 60.0,
            }),
            ..Sensors::default()
        }
    }
}

impl Default for Sensors {
    /// The report's rates; noises equal to the tracking spec's variances (so its filter is
    /// consistent); a gyro bias of about 1°/s drifting slowly.
    fn default() -> Self {
        let dip = 63.0_f64.to_radians();
        Sensors {
            imu_period: 0.04,
            gyro: Triad {
                s: IDENTITY,
                bias: [0.02, -0.015, 0.01],
                bias_walk: 1e-4,
                noise: 0.01,
            },
            accel: Triad::ideal(0.1),
            mag: Triad::ideal(1e-3_f64.sqrt()),
            mag_period: 0.14,
            mag_jitter: 0.005,
            gps_period: 1.0,
            gps_delay: 0.2,
            gps_pos_noise: 2.0,
            gps_vel_noise: 0.2,
            g0: 9.81,
            m_ned: [dip.cos(), 0.0, dip.sin()],
            fine_step: 0.001,
            mag_disturbance: None,
        }
    }
}

/// The generator's output: the sensor log and the truth at every IMU tick.
#[derive(Clone, Debug, Default)]
pub struct Simulation {
    pub log: SensorLog,
    pub truth: Table,
}

/// Kinematic truth at one instant.
#[derive(Clone, Copy, Debug)]
struct Kin {
    /// Body rate.
    w: V3,
    /// NED displacement from the segment start, velocity, acceleration.
    d: V3,
    v: V3,
    a: V3,
}

/// Sinusoid coefficients of a flight segment.
struct FlightShape {
    /// Per axis: (amplitude, harmonic) of the rates `A sin(2π m τ/D)`.
    rate: Vec<[(f64, f64); 3]>,
    /// Per axis: (amplitude, harmonic) of the displacement `C sin²(π n τ/D)`.
    disp: Vec<[(f64, f64); 3]>,
}

impl FlightShape {
    fn new(seed: u64) -> Self {
        let mut rng = StdRng::seed_from_u64(seed ^ 0x5eed_f11e);
        let mut rate = Vec::new();
        let mut disp = Vec::new();
        for _ in 0..3 {
            let mut r = [(0.0, 0.0); 3];
            let mut d = [(0.0, 0.0); 3];
            for axis in 0..3 {
                r[axis] = (
                    rng.random_range(-0.6..0.6),
                    f64::from(rng.random_range(2..12u32)),
                );
                d[axis] = (
                    rng.random_range(-20.0..20.0),
                    f64::from(rng.random_range(1..4u32)),
                );
            }
            rate.push(r);
            disp.push(d);
        }
        FlightShape { rate, disp }
    }

    fn kin(&self, tau: f64, dur: f64) -> Kin {
        use std::f64::consts::PI;
        let mut k = Kin {
            w: [0.0; 3],
            d: [0.0; 3],
            v: [0.0; 3],
            a: [0.0; 3],
        };
        for terms in &self.rate {
            for (axis, &(amp, m)) in terms.iter().enumerate() {
                k.w[axis] += amp * (2.0 * PI * m * tau / dur).sin();
            }
        }
        for terms in &self.disp {
            for (axis, &(c, n)) in terms.iter().enumerate() {
                let om = PI * n / dur;
                let s = (om * tau).sin();
                k.d[axis] += c * s * s;
                k.v[axis] += c * om * (2.0 * om * tau).sin();
                k.a[axis] += c * 2.0 * om * om * (2.0 * om * tau).cos();
            }
        }
        k
    }
}

fn segment_kin(m: &Motion, shape: Option<&FlightShape>, tau: f64) -> Kin {
    use std::f64::consts::PI;
    let zero = Kin {
        w: [0.0; 3],
        d: [0.0; 3],
        v: [0.0; 3],
        a: [0.0; 3],
    };
    match m {
        Motion::Rest { .. } => zero,
        Motion::Rotate {
            axis,
            turns,
            duration,
        } => {
            let peak = 2.0 * PI * turns / duration;
            let rate = peak * (1.0 - (2.0 * PI * tau / duration).cos());
            Kin {
                w: scale(unit(*axis), rate),
                ..zero
            }
        }
        Motion::Flight { duration, .. } => shape.map_or(zero, |s| s.kin(tau, *duration)),
    }
}

/// The truth over a profile: a function of time, integrated on the fine grid.
struct Truth<'a> {
    profile: &'a [Motion],
    shapes: Vec<Option<FlightShape>>,
    starts: Vec<f64>,
    /// Position at each segment start.
    origins: Vec<V3>,
}

impl<'a> Truth<'a> {
    fn new(profile: &'a [Motion]) -> Self {
        let shapes = profile
            .iter()
            .map(|m| match m {
                Motion::Flight { seed, .. } => Some(FlightShape::new(*seed)),
                _ => None,
            })
            .collect();
        let mut starts = Vec::new();
        let mut t = 0.0;
        for m in profile {
            starts.push(t);
            t += m.duration().max(0.0);
        }
        // Every segment returns to its start position (flights come back), so all origins
        // are the take-off point.
        let origins = vec![[0.0; 3]; profile.len()];
        Truth {
            profile,
            shapes,
            starts,
            origins,
        }
    }

    fn duration(&self) -> f64 {
        self.profile.iter().map(|m| m.duration().max(0.0)).sum()
    }

    /// Body rate, position, velocity and NED acceleration at `t`.
    fn at(&self, t: f64) -> (V3, V3, V3, V3) {
        let k = self.starts.partition_point(|&s| s <= t).saturating_sub(1);
        let (Some(m), Some(&s), Some(&o)) =
            (self.profile.get(k), self.starts.get(k), self.origins.get(k))
        else {
            return ([0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3]);
        };
        let tau = (t - s).clamp(0.0, m.duration());
        let kin = segment_kin(m, self.shapes.get(k).and_then(Option::as_ref), tau);
        (kin.w, add(o, kin.d), kin.v, kin.a)
    }
}

/// Names of the truth columns: the states of every spec that the generator knows.
pub fn truth_columns() -> Vec<String> {
    let mut c = Vec::new();
    for (block, n) in [("r", 3), ("v", 3), ("a", 3), ("q", 4), ("w", 3), ("b_g", 3)] {
        c.extend((0..n).map(|i| format!("{block}_{i}")));
    }
    for (block, n) in [("s_g", 9), ("s_a", 9), ("beta_a", 3), ("l_a", 6)] {
        c.extend((0..n).map(|i| format!("{block}_{i}")));
    }
    c
}

fn noise3(rng: &mut StdRng, sigma: f64) -> V3 {
    let mut n = || -> f64 { sigma * rng.sample::<f64, _>(StandardNormal) };
    [n(), n(), n()]
}

/// Generates the log and the truth for `profile` with `sensors`, seeded by `seed`.
pub fn simulate(profile: &[Motion], sensors: &Sensors, seed: u64) -> Result<Simulation, String> {
    let h = sensors.fine_step;
    let per_tick = (sensors.imu_period / h).round();
    if !(h > 0.0 && per_tick >= 1.0 && (per_tick * h - sensors.imu_period).abs() < 1e-9) {
        return Err(format!(
            "the IMU period {} s must be a whole number of fine steps of {h} s",
            sensors.imu_period
        ));
    }
    if !(sensors.mag_period > 2.0 * sensors.mag_jitter && sensors.gps_period > 0.0) {
        return Err("sensor periods must be positive and larger than the jitter".into());
    }
    let per_tick = per_tick as u64;
    let truth_fn = Truth::new(profile);
    let total = truth_fn.duration();
    check_duration(total, "simulate")?;
    let mut rng = StdRng::seed_from_u64(seed);
    let mut log = SensorLog::default();
    let mut truth = Table::new(truth_columns());
    let constants: Vec<f64> = {
        let sa = &sensors.accel.s;
        let mut c = flat(&sensors.gyro.s).to_vec();
        c.extend(flat(sa));
        c.extend(sensors.accel.bias);
        c.extend([sa[0][1], sa[0][2], sa[1][0], sa[1][2], sa[2][0], sa[2][1]]);
        c
    };
    let g = [0.0, 0.0, sensors.g0];
    let mut q: Quat = [1.0, 0.0, 0.0, 0.0];
    let (mut b_g, mut b_a, mut b_m) = (sensors.gyro.bias, sensors.accel.bias, sensors.mag.bias);
    let mut next_mag =
        sensors.mag_period + rng.random_range(-sensors.mag_jitter..=sensors.mag_jitter);
    // GPS fixes are taken at k·period − delay and arrive at k·period.
    let mut next_fix = sensors.gps_period - sensors.gps_delay;
    let mut pending_gps: Vec<(f64, V3, V3)> = Vec::new();
    let steps = (total / h).floor() as u64;
    for step in 0..=steps {
        let t = step as f64 * h;
        let (w, r, v, a) = truth_fn.at(t);
        if step % per_tick == 0 {
            let c = dcm(q);
            let gyro = add(
                add(mat_vec(&sensors.gyro.s, w), b_g),
                noise3(&mut rng, sensors.gyro.noise),
            );
            let f = mat_vec(&c, sub(a, g));
            let accel = add(
                add(mat_vec(&sensors.accel.s, f), b_a),
                noise3(&mut rng, sensors.accel.noise),
            );
            log.push(t, "gyro", gyro);
            log.push(t, "accel", accel);
            let mut row: Vec<f64> = r
                .iter()
                .chain(&v)
                .chain(&a)
                .chain(&q)
                .chain(&w)
                .chain(&b_g)
                .copied()
                .collect();
            row.extend(&constants);
            truth.t.push(t);
            truth.rows.push(row);
            let dt = sensors.imu_period;
            b_g = add(b_g, noise3(&mut rng, sensors.gyro.bias_walk * dt.sqrt()));
            b_a = add(b_a, noise3(&mut rng, sensors.accel.bias_walk * dt.sqrt()));
            b_m = add(b_m, noise3(&mut rng, sensors.mag.bias_walk * dt.sqrt()));
        }
        if t >= next_mag - h / 2.0 {
            let field = match &sensors.mag_disturbance {
                Some(d) => add(sensors.m_ned, d.at(t)),
                None => sensors.m_ned,
            };
            let m = mat_vec(&dcm(q), field);
            let y = add(
                add(mat_vec(&sensors.mag.s, m), b_m),
                noise3(&mut rng, sensors.mag.noise),
            );
            log.push(t, "mag", y);
            next_mag +=
                sensors.mag_period + rng.random_range(-sensors.mag_jitter..=sensors.mag_jitter);
        }
        if t >= next_fix - h / 2.0 {
            let pos = add(r, noise3(&mut rng, sensors.gps_pos_noise));
            let vel = add(v, noise3(&mut rng, sensors.gps_vel_noise));
            pending_gps.push((t + sensors.gps_delay, pos, vel));
            next_fix += sensors.gps_period;
        }
        // Advance the attitude by the exact exponential of the midpoint rate.
        let (w_mid, ..) = truth_fn.at(t + h / 2.0);
        q = normalize4(quat_mul(q, quat_exp(scale(w_mid, h))));
    }
    for (t, pos, vel) in pending_gps.into_iter().filter(|(t, ..)| *t <= total + 1e-9) {
        log.push(t, "gps_pos", pos);
        log.push(t, "gps_vel", vel);
    }
    log.sort_by_time();
    Ok(Simulation { log, truth })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{attitude_error, norm};

    #[test]
    fn rates_jitter_and_delay_are_the_reports() {
        let sim = simulate(&[Motion::Rest { duration: 10.0 }], &Sensors::default(), 1)
            .expect("simulates");
        let count = |s: &str| sim.log.of(s).count();
        assert_eq!(count("gyro"), 251);
        assert_eq!(count("accel"), 251);
        assert_eq!(count("gps_pos"), 10);
        // 10 s / 140 ms = 71.4 periods.
        assert!((70..=72).contains(&count("mag")), "{}", count("mag"));
        let mag_t: Vec<f64> = sim.log.of("mag").map(|s| s.t).collect();
        for w in mag_t.windows(2) {
            let d = w[1] - w[0];
            assert!((0.134..=0.146).contains(&d), "mag period {d}");
        }
        let first_gps = sim.log.of("gps_pos").next().map(|s| s.t);
        assert_eq!(first_gps, Some(1.0));
        let times: Vec<f64> = sim.log.samples.iter().map(|s| s.t).collect();
        assert!(times.windows(2).all(|w| w[0] <= w[1]));
    }

    #[test]
    fn rotations_integrate_to_the_commanded_turns() {
        // Two turns about x bring the attitude back; a quarter turn about z is a yaw of 90°.
        let cases: &[(V3, f64, Quat)] = &[
            ([1.0, 0.0, 0.0], 2.0, [1.0, 0.0, 0.0, 0.0]),
            (
                [0.0, 0.0, 1.0],
                0.25,
                [0.5_f64.sqrt(), 0.0, 0.0, 0.5_f64.sqrt()],
            ),
            (
                [1.0, 1.0, -1.0],
                0.5,
                [
                    0.0,
                    1.0 / 3f64.sqrt(),
                    1.0 / 3f64.sqrt(),
                    -1.0 / 3f64.sqrt(),
                ],
            ),
        ];
        for (axis, turns, want) in cases {
            let p = [Motion::Rotate {
                axis: *axis,
                turns: *turns,
                duration: 4.0,
            }];
            let sim = simulate(&p, &Sensors::default(), 3).expect("simulates");
            let c = |n: &str| sim.truth.column(n).expect("column");
            let last = sim.truth.rows.last().expect("rows");
            let q = [
                last[c("q_0")],
                last[c("q_1")],
                last[c("q_2")],
                last[c("q_3")],
            ];
            assert!(attitude_error(q, *want) < 1e-6, "{axis:?} {turns}: {q:?}");
        }
    }

    #[test]
    fn same_seed_same_log_and_flights_return_home() {
        let p = parse_profile("rest:1+flight:20+box:1", 9).expect("profile");
        let a = simulate(&p, &Sensors::default(), 42).expect("a");
        let b = simulate(&p, &Sensors::default(), 42).expect("b");
        assert_eq!(a.log, b.log);
        let c = simulate(&p, &Sensors::default(), 43).expect("c");
        assert_ne!(a.log, c.log);
        let last = a.truth.rows.last().expect("rows");
        assert!(norm([last[0], last[1], last[2]]) < 1e-6);
        assert!(parse_profile("rest+hover", 0).is_err());
        assert!(parse_profile("box:0", 0).is_err());
    }

    #[test]
    fn profiles_longer_than_an_hour_are_refused_before_anything_is_built() {
        assert!(
            parse_profile("box:42+rest:28", 1).is_ok(),
            "the README's hour"
        );
        for p in [
            "rest:1e300",
            "rest:3601",
            "box:1000000000000000000",
            "box:42+rest:29",
        ] {
            let e = parse_profile(p, 1).expect_err(p);
            assert!(e.contains("limit is 3600 s"), "{p}: {e}");
        }
        let long = [Motion::Rest { duration: 1e9 }];
        let e = simulate(&long, &Sensors::default(), 1).expect_err("refused");
        assert!(e.contains("limit"), "{e}");
    }
}
