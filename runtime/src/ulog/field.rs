//! The Earth field's direction in NED (`m_ned`, the tracking filters' parameter) from a
//! log, over the magnetometer samples taken at rest (within ±0.25 s of the sample every
//! gyro reading below 0.1 rad/s and every accelerometer reading within 0.5 m/s² of their
//! mean, whose norm is within 0.3 m/s² of 9.81):
//!
//! - with the log's onboard attitude: the mean of `C(q)ᵀ m̂` (each normalised reading
//!   rotated into NED by the attitude nearest in time), normalised — the dip and the
//!   declination the onboard estimator's heading implies, so that a filter given this
//!   `m_ned` has the onboard estimate's yaw reference;
//! - from gravity alone (no onboard attitude): the dip `I` from `sin I = ĝ·m̂` with
//!   `ĝ = −a/|a|` (down in body axes, the accelerometer reading `−g` at rest), and
//!   `m_ned = [cos I, 0, sin I]` (declination 0: yaw is then magnetic heading).
//!
//! Both dips are reported when both can be computed: their agreement checks that the
//! onboard quaternion's convention is the one assumed (a conjugated quaternion would tilt
//! the field by twice the board's tilt).

use crate::math::{dcm, dot, norm, unit, Quat, V3};

use super::sensors::Timed;

/// Rest: gyro norm below this [rad/s] …
const REST_GYRO: f64 = 0.1;
/// … accelerometer readings within this of their mean [m/s²] …
const REST_ACCEL_SPREAD: f64 = 0.5;
/// … whose norm is within this of [`G0`] [m/s²], over ± [`REST_HALF_WINDOW_US`].
const REST_G_TOLERANCE: f64 = 0.3;
const G0: f64 = 9.81;
const REST_HALF_WINDOW_US: f64 = 0.25e6;
/// The attitude sample nearest a magnetometer sample must be this close [µs].
const ATTITUDE_MAX_DT_US: f64 = 0.05e6;

/// The estimated field direction and how it was found.
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    /// Unit field direction in NED.
    pub m_ned: V3,
    /// Its dip below the horizon and declination east of north [°].
    pub dip_deg: f64,
    pub declination_deg: f64,
    /// How `m_ned` was found (for the printed summary).
    pub source: &'static str,
    /// Magnetometer samples at rest used (0: no rest found, every sample used).
    pub rest_samples: usize,
    /// The mean dip from gravity and the field at rest [°].
    pub dip_gravity_deg: Option<f64>,
    /// The dip of the field rotated into NED by the onboard attitude [°].
    pub dip_attitude_deg: Option<f64>,
}

/// The samples of `s` (sorted by time) within `[t − h, t + h]`.
fn window(s: &Timed, t: f64, h: f64) -> &[(f64, V3)] {
    let a = s.partition_point(|x| x.0 < t - h);
    let b = s.partition_point(|x| x.0 <= t + h);
    &s[a..b.max(a)]
}

/// The mean accelerometer reading around `t` when the IMU is at rest there.
fn rest_gravity(gyro: &Timed, accel: &Timed, t: f64) -> Option<V3> {
    let g = window(gyro, t, REST_HALF_WINDOW_US);
    let a = window(accel, t, REST_HALF_WINDOW_US);
    if g.len() < 3 || a.len() < 3 || g.iter().any(|(_, w)| norm(*w) >= REST_GYRO) {
        return None;
    }
    let n = a.len() as f64;
    let mean = a.iter().fold([0.0; 3], |m, (_, v)| {
        [m[0] + v[0] / n, m[1] + v[1] / n, m[2] + v[2] / n]
    });
    let still = a
        .iter()
        .all(|(_, v)| norm(crate::math::sub(*v, mean)) < REST_ACCEL_SPREAD);
    (still && (norm(mean) - G0).abs() < REST_G_TOLERANCE).then_some(mean)
}

/// The attitude nearest `t` (within [`ATTITUDE_MAX_DT_US`]).
fn attitude_at(att: &[(f64, Quat)], t: f64) -> Option<Quat> {
    let k = att.partition_point(|x| x.0 < t);
    [k.checked_sub(1), Some(k)]
        .into_iter()
        .flatten()
        .filter_map(|i| att.get(i))
        .filter(|x| (x.0 - t).abs() <= ATTITUDE_MAX_DT_US)
        .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
        .map(|x| x.1)
}

/// `C(q)ᵀ v`: a body vector in NED.
fn to_ned(q: Quat, v: V3) -> V3 {
    let c = dcm(q);
    [0, 1, 2].map(|j| c[0][j] * v[0] + c[1][j] * v[1] + c[2][j] * v[2])
}

fn dip_of(m: V3) -> f64 {
    (m[2] / norm(m)).clamp(-1.0, 1.0).asin().to_degrees()
}

fn mean(values: &[f64]) -> Option<f64> {
    (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
}

/// Estimates the field direction from the magnetometer samples `mag` (any scale), the
/// IMU and, when given, the onboard attitude. `None` without a usable sample.
pub fn estimate(
    gyro: &Timed,
    accel: &Timed,
    mag: &Timed,
    attitude: Option<&[(f64, Quat)]>,
) -> Option<Field> {
    let at_rest: Vec<(f64, V3, V3)> = mag
        .iter()
        .filter_map(|&(t, m)| rest_gravity(gyro, accel, t).map(|a| (t, unit(m), a)))
        .filter(|(_, m, _)| norm(*m) > 0.5)
        .collect();
    let dips: Vec<f64> = at_rest
        .iter()
        // ĝ = −â is down: sin I = ĝ·m̂.
        .map(|(_, m, a)| (-dot(unit(*a), *m)).clamp(-1.0, 1.0).asin().to_degrees())
        .collect();
    let dip_gravity_deg = mean(&dips);
    // The samples to rotate into NED: those at rest, or every one if none is.
    let pool: Vec<(f64, V3)> = if at_rest.is_empty() {
        mag.iter().map(|&(t, m)| (t, unit(m))).collect()
    } else {
        at_rest.iter().map(|&(t, m, _)| (t, m)).collect()
    };
    let in_ned: Vec<V3> = attitude
        .map(|att| {
            pool.iter()
                .filter_map(|&(t, m)| attitude_at(att, t).map(|q| to_ned(q, m)))
                .collect()
        })
        .unwrap_or_default();
    let rest_samples = at_rest.len();
    if !in_ned.is_empty() {
        let sum = in_ned.iter().fold([0.0; 3], |s, v| crate::math::add(s, *v));
        let m_ned = unit(sum);
        return Some(Field {
            m_ned,
            dip_deg: dip_of(m_ned),
            declination_deg: m_ned[1].atan2(m_ned[0]).to_degrees(),
            source: "the onboard attitude",
            rest_samples,
            dip_gravity_deg,
            dip_attitude_deg: Some(dip_of(m_ned)),
        });
    }
    let dip = dip_gravity_deg?;
    let (s, c) = dip.to_radians().sin_cos();
    Some(Field {
        m_ned: [c, 0.0, s],
        dip_deg: dip,
        declination_deg: 0.0,
        source: "gravity and the field at rest (declination 0)",
        rest_samples,
        dip_gravity_deg,
        dip_attitude_deg: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{mat_vec, quat_exp};

    /// A board at rest at attitude `q` for 2 s in a field of dip 60° and declination 10°.
    fn at_rest(q: Quat) -> (Timed, Timed, Timed, Vec<(f64, Quat)>) {
        let (dip, dec) = (60f64.to_radians(), 10f64.to_radians());
        let m = [dip.cos() * dec.cos(), dip.cos() * dec.sin(), dip.sin()];
        let c = dcm(q);
        let a = mat_vec(&c, [0.0, 0.0, -G0]);
        let mb = mat_vec(&c, crate::math::scale(m, 0.5));
        let ticks =
            |dt: f64| -> Vec<f64> { (0..(2e6 / dt) as usize).map(|k| k as f64 * dt).collect() };
        let gyro = ticks(4e3)
            .iter()
            .map(|&t| (t, [0.01, -0.01, 0.0]))
            .collect();
        let accel = ticks(4e3).iter().map(|&t| (t, a)).collect();
        let mag = ticks(1e4).iter().map(|&t| (t, mb)).collect();
        let att = ticks(1e4).iter().map(|&t| (t, q)).collect();
        (gyro, accel, mag, att)
    }

    #[test]
    fn the_field_is_found_with_and_without_the_attitude() {
        let q = quat_exp([0.3, -0.2, 2.0]);
        let (g, a, m, att) = at_rest(q);
        let f = estimate(&g, &a, &m, Some(&att)).expect("a field");
        assert!((f.dip_deg - 60.0).abs() < 1e-9, "{f:?}");
        assert!((f.declination_deg - 10.0).abs() < 1e-9, "{f:?}");
        assert!(
            (f.dip_gravity_deg.expect("dip") - 60.0).abs() < 1e-9,
            "{f:?}"
        );
        assert!(f.rest_samples > 150, "{f:?}");
        let f = estimate(&g, &a, &m, None).expect("a field");
        let want = [60f64.to_radians().cos(), 0.0, 60f64.to_radians().sin()];
        assert!(norm(crate::math::sub(f.m_ned, want)) < 1e-9, "{f:?}");
        // The conjugated quaternion tilts the field: the two dips disagree.
        let conj = crate::math::conj(q);
        let f = estimate(&g, &a, &m, Some(&[(0.0, conj), (2e6, conj)])).expect("a field");
        let gap = (f.dip_attitude_deg.expect("dip") - f.dip_gravity_deg.expect("dip")).abs();
        assert!(gap > 5.0, "{f:?}");
    }

    #[test]
    fn motion_is_not_rest() {
        let (g, a, m, _) = at_rest([1.0, 0.0, 0.0, 0.0]);
        let spinning: Timed = g.iter().map(|&(t, _)| (t, [0.0, 0.0, 1.0])).collect();
        let f = estimate(&spinning, &a, &m, None);
        assert!(f.is_none(), "{f:?}");
        assert!(estimate(&g, &a, &Vec::new(), None).is_none());
    }
}
