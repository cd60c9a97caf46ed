//! The sensor samples of a ULog file, in the log's own units and body frame (FRD: x
//! forward, y right, z down — MODEL.md's body frame), with their times [µs]:
//!
//! | sensor | topic (first found) | fields | time |
//! |---|---|---|---|
//! | gyro [rad/s] | `sensor_combined` | `gyro_rad[i]` | `timestamp` |
//! | | `vehicle_imu` | `delta_angle[i] / delta_angle_dt` | `timestamp_sample` |
//! | accel [m/s²] | `sensor_combined` | `accelerometer_m_s2[i]` | `timestamp + accelerometer_timestamp_relative` |
//! | | `vehicle_imu` | `delta_velocity[i] / delta_velocity_dt` | `timestamp_sample` |
//! | mag [gauss] | `vehicle_magnetometer` | `magnetometer_ga[i]` | `timestamp_sample` |
//! | | `sensor_combined` (older logs) | `magnetometer_ga[i]`, a new sample when its time changes | `timestamp + magnetometer_timestamp_relative` |
//! | | `sensor_mag` | `x, y, z` | `timestamp_sample` |
//! | GPS | `vehicle_gps_position`, `sensor_gps` | `latitude_deg`/`longitude_deg`/`altitude_ellipsoid_m` (or `lat`/`lon` in 1e-7°, `alt_ellipsoid` in mm; the MSL altitude when no ellipsoid height is logged, or one is 0), `vel_n_m_s`/`vel_e_m_s`/`vel_d_m_s` when `vel_ned_valid`; only fixes with `fix_type` ≥ 3 (3-D) | `timestamp_sample` |
//!
//! (`timestamp_sample`, when a topic has it and it is non-zero, else `timestamp`.) The
//! calibrated topics come first: PX4 applies its own sensor calibration before
//! publishing `sensor_combined` and `vehicle_magnetometer`.

use super::read::{Topic, Topics};
use crate::geodesy::Geodetic;
use crate::math::V3;

/// The `*_timestamp_relative` value PX4 logs for "no sample".
const RELATIVE_INVALID: f64 = 2_147_483_647.0;

/// Timed 3-axis samples: time [µs], value.
pub type Timed = Vec<(f64, V3)>;

/// One GPS fix.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fix {
    pub t_us: f64,
    pub geo: Geodetic,
    /// The altitude above mean sea level [m] (`NaN` when not logged).
    pub msl: f64,
    /// NED velocity [m/s], when the receiver says it is valid.
    pub vel: Option<V3>,
}

/// The three columns `prefix[0]`, `prefix[1]`, `prefix[2]` (or `x`, `y`, `z`).
fn axes<'a>(t: &'a Topic, prefix: &str) -> Option<[&'a [f64]; 3]> {
    let col = |i: usize| t.col(&format!("{prefix}[{i}]"));
    Some([col(0)?, col(1)?, col(2)?])
}

fn xyz(t: &Topic) -> Option<[&[f64]; 3]> {
    Some([t.col("x")?, t.col("y")?, t.col("z")?])
}

/// Per message: `timestamp_sample` when present and non-zero, else `timestamp`.
pub fn sample_times(t: &Topic) -> Option<Vec<f64>> {
    let stamp = t.col("timestamp")?;
    Some(match t.col("timestamp_sample") {
        Some(s) => s
            .iter()
            .zip(stamp)
            .map(|(&s, &t)| if s > 0.0 { s } else { t })
            .collect(),
        None => stamp.to_vec(),
    })
}

/// The samples of `cols` at `times`, finite ones with a positive time only.
fn timed(times: &[f64], cols: [&[f64]; 3], scale: impl Fn(usize) -> f64) -> Timed {
    times
        .iter()
        .enumerate()
        .filter_map(|(k, &t)| {
            let s = scale(k);
            let v = [
                cols[0].get(k)? * s,
                cols[1].get(k)? * s,
                cols[2].get(k)? * s,
            ];
            (t > 0.0 && v.iter().all(|x| x.is_finite())).then_some((t, v))
        })
        .collect()
}

/// Gyro and accelerometer samples and the topic they came from.
pub fn imu(topics: &Topics) -> Result<(Timed, Timed, &'static str), String> {
    if let Some(t) = topics.get("sensor_combined") {
        let stamp = t.col("timestamp");
        let (gyro, acc) = (axes(t, "gyro_rad"), axes(t, "accelerometer_m_s2"));
        if let (Some(stamp), Some(gyro), Some(acc)) = (stamp, gyro, acc) {
            let rel = t.col("accelerometer_timestamp_relative");
            let acc_times: Vec<f64> = stamp
                .iter()
                .enumerate()
                .map(|(k, &s)| match rel.and_then(|r| r.get(k)) {
                    Some(&r) if r == RELATIVE_INVALID || !r.is_finite() => f64::NAN,
                    Some(&r) => s + r,
                    None => s,
                })
                .collect();
            return Ok((
                timed(stamp, gyro, |_| 1.0),
                timed(&acc_times, acc, |_| 1.0),
                "sensor_combined",
            ));
        }
    }
    if let Some(t) = topics.get("vehicle_imu") {
        let times = sample_times(t);
        let (da, dv) = (axes(t, "delta_angle"), axes(t, "delta_velocity"));
        let (dta, dtv) = (t.col("delta_angle_dt"), t.col("delta_velocity_dt"));
        if let (Some(times), Some(da), Some(dv), Some(dta), Some(dtv)) = (times, da, dv, dta, dtv) {
            let per_second = |dt: &[f64], k: usize| dt.get(k).map_or(f64::NAN, |d| 1e6 / d);
            return Ok((
                timed(&times, da, |k| per_second(dta, k)),
                timed(&times, dv, |k| per_second(dtv, k)),
                "vehicle_imu",
            ));
        }
    }
    Err(missing(
        topics,
        "`sensor_combined` (gyro_rad, accelerometer_m_s2) or `vehicle_imu` (delta_angle, \
         delta_velocity) for the gyro and the accelerometer",
    ))
}

/// The error of a log without a needed topic, listing the topics it has.
pub fn missing(topics: &Topics, what: &str) -> String {
    let mut names = topics.all_names.clone();
    names.sort();
    let shown: Vec<String> = names.iter().take(30).cloned().collect();
    let more = if names.len() > 30 {
        format!(" and {} more", names.len() - 30)
    } else {
        String::new()
    };
    format!(
        "the log has no {what}; its topics: {}{more}",
        if shown.is_empty() {
            "none".to_owned()
        } else {
            shown.join(", ")
        }
    )
}

/// Magnetometer samples [gauss] and their topic, if the log has any.
pub fn mag(topics: &Topics) -> Option<(Timed, &'static str)> {
    if let Some(t) = topics.get("vehicle_magnetometer") {
        if let (Some(times), Some(m)) = (sample_times(t), axes(t, "magnetometer_ga")) {
            return Some((timed(&times, m, |_| 1.0), "vehicle_magnetometer"));
        }
    }
    if let Some(t) = topics.get("sensor_combined") {
        if let Some(s) = packed_mag(t) {
            return Some((s, "sensor_combined"));
        }
    }
    let t = topics.get("sensor_mag")?;
    let (times, m) = (sample_times(t)?, xyz(t)?);
    Some((timed(&times, m, |_| 1.0), "sensor_mag"))
}

/// The magnetometer packed into older `sensor_combined` messages: each message repeats
/// the latest reading; a new reading is one whose time (`timestamp +
/// magnetometer_timestamp_relative`) changed.
fn packed_mag(t: &Topic) -> Option<Timed> {
    let stamp = t.col("timestamp")?;
    let rel = t.col("magnetometer_timestamp_relative")?;
    let m = axes(t, "magnetometer_ga")?;
    let times: Vec<f64> = stamp
        .iter()
        .zip(rel)
        .map(|(&s, &r)| {
            if r == RELATIVE_INVALID {
                f64::NAN
            } else {
                s + r
            }
        })
        .collect();
    let mut out: Timed = Vec::new();
    for (t, v) in timed(&times, m, |_| 1.0) {
        if out.last().is_none_or(|(last, _)| t != *last) {
            out.push((t, v));
        }
    }
    (!out.is_empty()).then_some(out)
}

/// The 3-D GPS fixes and their topic, if the log has any.
pub fn gps(topics: &Topics) -> Option<(Vec<Fix>, &'static str)> {
    let (name, t) = topics.first(&["vehicle_gps_position", "sensor_gps"])?;
    let times = sample_times(t)?;
    let deg = |new: &str, old: &str| -> Option<Vec<f64>> {
        t.col(new)
            .map(<[f64]>::to_vec)
            .or_else(|| t.col(old).map(|v| v.iter().map(|x| x * 1e-7).collect()))
    };
    let metres = |new: &str, old: &str| -> Option<Vec<f64>> {
        t.col(new)
            .map(<[f64]>::to_vec)
            .or_else(|| t.col(old).map(|v| v.iter().map(|x| x * 1e-3).collect()))
    };
    let (lat, lon) = (deg("latitude_deg", "lat")?, deg("longitude_deg", "lon")?);
    let msl = metres("altitude_msl_m", "alt");
    let fix = t.col("fix_type")?;
    let h = height(
        metres("altitude_ellipsoid_m", "alt_ellipsoid"),
        msl.clone(),
        fix,
    )?;
    let vel = axes3(t, ["vel_n_m_s", "vel_e_m_s", "vel_d_m_s"]);
    let vel_ok = t.col("vel_ned_valid");
    let fixes: Vec<Fix> = (0..times.len())
        .filter(|&k| fix.get(k).is_some_and(|&f| f >= 3.0) && times[k] > 0.0)
        .filter_map(|k| {
            let geo = Geodetic::from_degrees(*lat.get(k)?, *lon.get(k)?, *h.get(k)?);
            let v = vel.and_then(|c| Some([*c[0].get(k)?, *c[1].get(k)?, *c[2].get(k)?]));
            let valid = vel_ok.is_none_or(|ok| ok.get(k).is_some_and(|&b| b != 0.0));
            let v = v.filter(|v| valid && v.iter().all(|x| x.is_finite()));
            let msl = msl.as_ref().and_then(|m| m.get(k).copied());
            geo.is_plausible().then_some(Fix {
                t_us: times[k],
                geo,
                msl: msl.unwrap_or(f64::NAN),
                vel: v,
            })
        })
        .collect();
    (!fixes.is_empty()).then_some((fixes, name))
}

/// The heights for the ECEF transform: the ellipsoid height when the receiver gives one
/// for every 3-D fix (some log 0 when they have none), else the MSL altitude (the geoid
/// undulation, tens of metres, then scales the local frame by about 1e-5: 1 cm per km).
fn height(ellipsoid: Option<Vec<f64>>, msl: Option<Vec<f64>>, fix: &[f64]) -> Option<Vec<f64>> {
    let complete = |h: &Vec<f64>| {
        h.iter()
            .zip(fix)
            .all(|(h, f)| *f < 3.0 || (*h != 0.0 && h.is_finite()))
    };
    match ellipsoid {
        Some(h) if complete(&h) || msl.is_none() => Some(h),
        _ => msl,
    }
}

fn axes3<'a>(t: &'a Topic, names: [&str; 3]) -> Option<[&'a [f64]; 3]> {
    Some([t.col(names[0])?, t.col(names[1])?, t.col(names[2])?])
}

/// Every field [`imu`], [`mag`] and [`gps`] read, per topic.
pub const FIELDS: &[(&str, &[&str])] = &[
    (
        "sensor_combined",
        &[
            "timestamp",
            "gyro_rad[0]",
            "gyro_rad[1]",
            "gyro_rad[2]",
            "accelerometer_m_s2[0]",
            "accelerometer_m_s2[1]",
            "accelerometer_m_s2[2]",
            "accelerometer_timestamp_relative",
            "magnetometer_ga[0]",
            "magnetometer_ga[1]",
            "magnetometer_ga[2]",
            "magnetometer_timestamp_relative",
        ],
    ),
    (
        "vehicle_imu",
        &[
            "timestamp",
            "timestamp_sample",
            "delta_angle[0]",
            "delta_angle[1]",
            "delta_angle[2]",
            "delta_angle_dt",
            "delta_velocity[0]",
            "delta_velocity[1]",
            "delta_velocity[2]",
            "delta_velocity_dt",
        ],
    ),
    (
        "vehicle_magnetometer",
        &[
            "timestamp",
            "timestamp_sample",
            "magnetometer_ga[0]",
            "magnetometer_ga[1]",
            "magnetometer_ga[2]",
        ],
    ),
    (
        "sensor_mag",
        &["timestamp", "timestamp_sample", "x", "y", "z"],
    ),
    ("vehicle_gps_position", GPS_FIELDS),
    ("sensor_gps", GPS_FIELDS),
];

const GPS_FIELDS: &[&str] = &[
    "timestamp",
    "timestamp_sample",
    "latitude_deg",
    "longitude_deg",
    "altitude_ellipsoid_m",
    "altitude_msl_m",
    "lat",
    "lon",
    "alt",
    "alt_ellipsoid",
    "fix_type",
    "vel_n_m_s",
    "vel_e_m_s",
    "vel_d_m_s",
    "vel_ned_valid",
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ellipsoid_height_is_used_only_when_every_fix_has_one() {
        let fix = [0.0, 3.0, 3.0];
        let msl = Some(vec![0.0, 488.0, 489.0]);
        // (ellipsoid heights, expected): a 0 on a 3-D fix means "not given".
        let cases: &[(Option<Vec<f64>>, Vec<f64>)] = &[
            (Some(vec![0.0, 535.0, 536.0]), vec![0.0, 535.0, 536.0]),
            (Some(vec![0.0, 0.0, 536.0]), vec![0.0, 488.0, 489.0]),
            (Some(vec![0.0, f64::NAN, 536.0]), vec![0.0, 488.0, 489.0]),
            (None, vec![0.0, 488.0, 489.0]),
        ];
        for (ellipsoid, want) in cases {
            assert_eq!(
                height(ellipsoid.clone(), msl.clone(), &fix).as_ref(),
                Some(want)
            );
        }
        assert_eq!(height(Some(vec![1.0]), None, &[3.0]), Some(vec![1.0]));
        assert_eq!(height(None, None, &[3.0]), None);
    }
}
