//! Coarse alignment: the initial attitude from the log's first accelerometer and
//! magnetometer samples, as a real filter starts (PX4's EKF2 levels from the averaged
//! accelerometer and takes the heading from the magnetometer before it fuses anything).
//!
//! A spec's initial attitude is a constant (the identity for the shipped specs). On a
//! real log the vehicle may point anywhere: 150° of yaw error makes every magnetometer
//! innovation a gate violation, and the filter never turns. With `[align]` in the run
//! config, the run loop averages the accelerometer and magnetometer over the first
//! `seconds` of the log and solves for the attitude by TRIAD: gravity (the accelerometer
//! at rest reads `C(q)(−g)`, MODEL.md's eq. 24 with `a = 0`) is the primary direction,
//! exact; the field (`C(q) m_ned`) fixes the heading about it. The raw samples are used,
//! before the spec's calibration (`S_a`, `β_a`): a few degrees, which the filter then
//! refines. Without magnetometer samples in the window the heading stays the spec's.

use std::cmp::Ordering;

use serde::Deserialize;

use crate::filter::DynFilter;
use crate::log::SensorLog;
use crate::math::{cross, dcm, euler_deg, norm, unit, Quat, M3, V3};

/// `[align]` of the run config: which sensors, state and field, over how long.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Align {
    /// Seconds from the log's first sample averaged (default 0.5).
    #[serde(default = "default_seconds")]
    pub seconds: f64,
    /// The accelerometer's sensor in the log (default `accel`).
    #[serde(default = "default_accel")]
    pub accel: String,
    /// The magnetometer's sensor in the log (default `mag`).
    #[serde(default = "default_mag")]
    pub mag: String,
    /// The filter's parameter holding the field direction in NED (default `m_ned`).
    #[serde(default = "default_field")]
    pub field: String,
    /// The quaternion state set (default `q`).
    #[serde(default = "default_state")]
    pub state: String,
}

/// The longest averaging window [s].
pub const MAX_SECONDS: f64 = 60.0;

fn default_seconds() -> f64 {
    0.5
}
fn default_accel() -> String {
    "accel".into()
}
fn default_mag() -> String {
    "mag".into()
}
fn default_field() -> String {
    "m_ned".into()
}
fn default_state() -> String {
    "q".into()
}

impl Default for Align {
    fn default() -> Self {
        Align {
            seconds: default_seconds(),
            accel: default_accel(),
            mag: default_mag(),
            field: default_field(),
            state: default_state(),
        }
    }
}

/// What the alignment found, for the run's summary.
#[derive(Clone, Debug, PartialEq)]
pub struct Aligned {
    /// The attitude set.
    pub q: Quat,
    pub accel_samples: usize,
    /// 0: the heading is the spec's.
    pub mag_samples: usize,
}

impl std::fmt::Display for Aligned {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [roll, pitch, yaw] = euler_deg(self.q);
        write!(
            f,
            "aligned: roll {roll:.1}°, pitch {pitch:.1}°, yaw {yaw:.1}° from {} accelerometer",
            self.accel_samples
        )?;
        match self.mag_samples {
            0 => write!(f, " samples (no magnetometer sample: the spec's heading)"),
            n => write!(f, " and {n} magnetometer samples"),
        }
    }
}

impl Align {
    /// Checks the keys against `f`: the state is a 4-element block, the field a
    /// 3-element parameter, the window in (0, [`MAX_SECONDS`]].
    pub fn check(&self, f: &dyn DynFilter) -> Result<(), (&'static str, String)> {
        if !(self.seconds > 0.0 && self.seconds <= MAX_SECONDS) {
            let s = self.seconds;
            return Err((
                "seconds",
                format!("{s}: expected a time in (0, {MAX_SECONDS}] s"),
            ));
        }
        if !f
            .blocks()
            .iter()
            .any(|b| b.name == self.state && b.len == 4)
        {
            let name = &self.state;
            return Err((
                "state",
                format!("`{}` has no quaternion state `{name}`", f.name()),
            ));
        }
        if f.param(&self.field).map(<[f64]>::len) != Some(3) {
            let name = &self.field;
            return Err((
                "field",
                format!("`{}` has no 3-vector parameter `{name}`", f.name()),
            ));
        }
        Ok(())
    }

    /// Sets `f`'s attitude from the first `seconds` of `log` (checked with [`Self::check`]
    /// first). An error when the log has no accelerometer sample there, or the averaged
    /// vectors are degenerate.
    pub fn apply(&self, f: &mut dyn DynFilter, log: &SensorLog) -> Result<Aligned, String> {
        let id = |name: &str| log.sensors.iter().position(|s| s == name);
        let accel_id = id(&self.accel)
            .ok_or_else(|| format!("align: the log has no sensor `{}`", self.accel))?;
        let t0 = log
            .samples
            .iter()
            .map(|s| s.t)
            .fold(f64::INFINITY, f64::min);
        let window = |sensor: Option<usize>| {
            let (mut sum, mut n) = ([0.0; 3], 0);
            for s in &log.samples {
                let inside = s.t <= t0 + self.seconds && s.v.iter().all(|x| x.is_finite());
                if Some(s.sensor) == sensor && inside {
                    (0..3).for_each(|i| sum[i] += s.v[i]);
                    n += 1;
                }
            }
            (sum, n)
        };
        let (specific_force, accel_samples) = window(Some(accel_id));
        if accel_samples == 0 {
            return Err(format!(
                "align: no `{}` sample in the first {} s",
                self.accel, self.seconds
            ));
        }
        let (field_body, mag_samples) = window(id(&self.mag));
        let offset = f
            .blocks()
            .into_iter()
            .find(|b| b.name == self.state)
            .map_or(0, |b| b.offset);
        let current: Quat = std::array::from_fn(|i| f.state()[offset + i]);
        let m_ned: V3 = match f.param(&self.field) {
            Some(&[x, y, z]) => [x, y, z],
            _ => return Err(format!("align: no 3-vector parameter `{}`", self.field)),
        };
        let down = unit([-specific_force[0], -specific_force[1], -specific_force[2]]);
        // Without a field sample, the heading reference is the current attitude's north.
        let (reference, observed) = if mag_samples > 0 {
            (m_ned, field_body)
        } else {
            let north = [1.0, 0.0, 0.0];
            (north, crate::math::mat_vec(&dcm(current), north))
        };
        let c = triad(down, observed, reference).ok_or_else(|| {
            "align: the accelerometer and the field are parallel or zero in the window".to_owned()
        })?;
        let q = quat_from_dcm(&c);
        f.state_mut()[offset..offset + 4].copy_from_slice(&q);
        Ok(Aligned {
            q,
            accel_samples,
            mag_samples,
        })
    }
}

/// `C` (NED to body) with `C·[0, 0, 1] = down` exactly and `C·reference` in the plane of
/// `down` and `observed` (TRIAD); `None` when a pair is parallel or a vector zero.
pub fn triad(down: V3, observed: V3, reference: V3) -> Option<M3> {
    let d_ned = [0.0, 0.0, 1.0];
    let e_body = cross(down, observed);
    let e_ned = cross(d_ned, reference);
    // Not a clear cross product: a parallel pair, a zero or a non-finite vector.
    let tiny = |v: V3, scale: f64| norm(v).partial_cmp(&(1e-9 * scale)) != Some(Ordering::Greater);
    if tiny(e_body, norm(down) * norm(observed)) || tiny(e_ned, norm(reference)) {
        return None;
    }
    let body = frame(unit(down), unit(e_body));
    let ned = frame(d_ned, unit(e_ned));
    // C = Σ body_k ned_kᵀ: maps each NED axis of the triad onto its body twin.
    Some(std::array::from_fn(|i| {
        std::array::from_fn(|j| (0..3).map(|k| body[k][i] * ned[k][j]).sum())
    }))
}

/// The orthonormal triad `[a, b, a × b]` of unit, orthogonal `a` and `b`.
fn frame(a: V3, b: V3) -> [V3; 3] {
    [a, b, cross(a, b)]
}

/// The unit quaternion (scalar first, `q0 ≥ 0`) whose [`dcm`] is the rotation matrix `c`
/// (Shepperd's method: the largest of the four squared components first, so no division
/// by a small number).
pub fn quat_from_dcm(c: &M3) -> Quat {
    let tr = c[0][0] + c[1][1] + c[2][2];
    // 4·q_k² for k = 0..3, from the trace and the diagonal.
    let squares = [
        1.0 + tr,
        1.0 + 2.0 * c[0][0] - tr,
        1.0 + 2.0 * c[1][1] - tr,
        1.0 + 2.0 * c[2][2] - tr,
    ];
    let k = (0..4).fold(0, |m, i| if squares[i] > squares[m] { i } else { m });
    let big = squares[k].max(0.0).sqrt() / 2.0;
    // Off-diagonal sums and differences of dcm(q), each 4 times a product of components.
    let q0q1 = (c[1][2] - c[2][1]) / 4.0;
    let q0q2 = (c[2][0] - c[0][2]) / 4.0;
    let q0q3 = (c[0][1] - c[1][0]) / 4.0;
    let q1q2 = (c[0][1] + c[1][0]) / 4.0;
    let q1q3 = (c[2][0] + c[0][2]) / 4.0;
    let q2q3 = (c[1][2] + c[2][1]) / 4.0;
    let q = match k {
        0 => [big, q0q1 / big, q0q2 / big, q0q3 / big],
        1 => [q0q1 / big, big, q1q2 / big, q1q3 / big],
        2 => [q0q2 / big, q1q2 / big, big, q2q3 / big],
        _ => [q0q3 / big, q1q3 / big, q2q3 / big, big],
    };
    let sign = if q[0] < 0.0 { -1.0 } else { 1.0 };
    let n = dot4(q, q).sqrt();
    q.map(|x| sign * x / n)
}

fn dot4(a: Quat, b: Quat) -> f64 {
    (0..4).map(|i| a[i] * b[i]).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{mat_vec, quat_exp, quat_mul};

    /// The largest component difference of two attitudes, the sign of `b` aligned with
    /// `a` (`attitude_error`'s arccosine resolves only about 3e-8 rad near zero).
    fn distance(a: Quat, b: Quat) -> f64 {
        let sign = if dot4(a, b) < 0.0 { -1.0 } else { 1.0 };
        (0..4)
            .map(|i| (a[i] - sign * b[i]).abs())
            .fold(0.0, f64::max)
    }

    /// Attitudes all over the sphere, the singular pitches ±90° and the identity included.
    fn attitudes() -> Vec<Quat> {
        let mut qs = vec![
            [1.0, 0.0, 0.0, 0.0],
            quat_exp([0.0, std::f64::consts::FRAC_PI_2, 0.0]),
        ];
        qs.push(quat_exp([0.0, -std::f64::consts::FRAC_PI_2, 0.0]));
        qs.push(quat_exp([std::f64::consts::PI, 0.0, 0.0]));
        for k in 0..40 {
            let x = f64::from(k);
            let axis = unit([
                (0.7 * x).sin(),
                (1.3 * x + 1.0).cos(),
                (0.4 * x).sin() + 0.2,
            ]);
            let angle = 0.16 * x;
            qs.push(quat_mul(
                quat_exp(crate::math::scale(axis, angle)),
                qs[k as usize % 4],
            ));
        }
        qs
    }

    #[test]
    fn quat_from_dcm_inverts_dcm_everywhere() {
        for q in attitudes() {
            let back = quat_from_dcm(&dcm(q));
            assert!(distance(q, back) < 1e-14, "{q:?} -> {back:?}");
            assert!(back[0] >= 0.0);
        }
    }

    #[test]
    fn triad_recovers_the_attitude_from_gravity_and_the_field() {
        let m_ned = unit([0.45, 0.05, 0.89]);
        for q in attitudes() {
            let c = dcm(q);
            let down = mat_vec(&c, [0.0, 0.0, 1.0]);
            // A field measured 20 % too long and with a bias: the heading is still exact.
            let observed = crate::math::scale(mat_vec(&c, m_ned), 1.2);
            let found = triad(down, observed, m_ned).expect("not degenerate");
            let error = distance(q, quat_from_dcm(&found));
            assert!(error < 1e-14, "{q:?}: {error}");
        }
    }

    #[test]
    fn a_vertical_field_or_a_zero_vector_is_degenerate() {
        let down = [0.0, 0.0, 1.0];
        assert_eq!(triad(down, [0.0, 0.0, 2.0], [0.4, 0.0, 0.9]), None);
        assert_eq!(triad(down, [0.4, 0.0, 0.9], [0.0, 0.0, 1.0]), None);
        assert_eq!(triad([0.0; 3], [0.4, 0.0, 0.9], [0.4, 0.0, 0.9]), None);
    }

    #[test]
    fn euler_angles_of_known_rotations() {
        let deg = std::f64::consts::PI / 180.0;
        let yaw150 = quat_exp([0.0, 0.0, 150.0 * deg]);
        let roll10 = quat_exp([10.0 * deg, 0.0, 0.0]);
        // NED to body: yaw first, then roll about the new x axis.
        let q = quat_mul(yaw150, roll10);
        let e = euler_deg(q);
        for (got, want) in e.iter().zip([10.0, 0.0, 150.0]) {
            assert!((got - want).abs() < 1e-9, "{e:?}");
        }
    }
}
