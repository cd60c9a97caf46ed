//! The log's own onboard estimate as a reference table, in the estimate file's column
//! names so that `estc compare` and `estc plot --truth` read it directly:
//!
//! - `q_0..q_3` from `vehicle_attitude.q` at `timestamp_sample` (else `timestamp`).
//!   PX4's quaternion is Hamilton, scalar first, rotating FRD body vectors into NED; its
//!   conjugate rotates NED into body, so its matrix transposed is MODEL.md's `C(q)`
//!   (NED to body) of the same four numbers: no conversion. Each quaternion is
//!   normalised and its sign made continuous (`q·q_prev ≥ 0`, the first with `q_0 ≥ 0`).
//! - `r_0..r_2`, `v_0..v_2` from `vehicle_local_position` (`x, y, z`, `vx, vy, vz`,
//!   NED), interpolated linearly onto the attitude times between two valid samples at
//!   most 1 s apart, `NaN` elsewhere: velocity where `v_xy_valid`/`v_z_valid`, position
//!   where `xy_valid`/`z_valid` and the onboard origin (`ref_lat`, `ref_lon`, `ref_alt`,
//!   `xy_global`/`z_global`) is known and the log has a GPS fix, shifted from the onboard
//!   origin to the import's (the first fix) through the same WGS-84 transform (the two
//!   tangent planes' small rotation neglected: 1.6e-4 rad per km between the origins).

use super::read::{Topic, Topics};
use super::sensors::sample_times;
use crate::geodesy::{Geodetic, LocalNed};
use crate::log::Table;
use crate::math::{normalize4, Quat, V3};

/// The longest span over which a local position is interpolated [s].
const MAX_SPAN_US: f64 = 1e6;

/// The import's NED origin: its frame and the geoid offset (ellipsoid height − MSL
/// altitude) of the first fix, to bring the onboard origin's MSL altitude onto it.
pub struct Origin {
    pub ned: LocalNed,
    pub geoid_offset: f64,
}

/// The onboard attitude: time [µs] and quaternion, normalised, sign continuous.
pub fn attitude(topics: &Topics) -> Option<Vec<(f64, Quat)>> {
    let t = topics.get("vehicle_attitude")?;
    let times = sample_times(t)?;
    let q: Vec<&[f64]> = (0..4)
        .map(|i| t.col(&format!("q[{i}]")))
        .collect::<Option<_>>()?;
    let mut out: Vec<(f64, Quat)> = Vec::with_capacity(times.len());
    for (k, &tk) in times.iter().enumerate() {
        let raw = [q[0].get(k), q[1].get(k), q[2].get(k), q[3].get(k)];
        let Some(raw) = raw.iter().map(|v| v.copied()).collect::<Option<Vec<f64>>>() else {
            continue;
        };
        let n2: f64 = raw.iter().map(|v| v * v).sum();
        if !(tk > 0.0 && n2 > 0.5 && n2.is_finite()) {
            continue;
        }
        let mut qk = normalize4([raw[0], raw[1], raw[2], raw[3]]);
        let prev = out.last().map_or([1.0, 0.0, 0.0, 0.0], |p| p.1);
        if prev.iter().zip(&qk).map(|(a, b)| a * b).sum::<f64>() < 0.0 {
            qk = qk.map(|v| -v);
        }
        out.push((tk, qk));
    }
    (!out.is_empty()).then_some(out)
}

/// One local-position sample: time [µs], position in the import's frame, velocity.
type Local = (f64, Option<V3>, Option<V3>);

fn flag(t: &Topic, name: &str, k: usize) -> bool {
    t.col(name)
        .is_none_or(|c| c.get(k).is_some_and(|&v| v != 0.0))
}

/// The onboard origin's offset in the import's frame at sample `k`, if known.
fn origin_offset(t: &Topic, k: usize, origin: &Origin) -> Option<V3> {
    let lat = *t.col("ref_lat")?.get(k)?;
    let lon = *t.col("ref_lon")?.get(k)?;
    let alt = *t.col("ref_alt")?.get(k)?;
    let geo = Geodetic::from_degrees(lat, lon, alt + origin.geoid_offset);
    let known = flag(t, "xy_global", k) && (lat != 0.0 || lon != 0.0) && geo.is_plausible();
    known.then(|| origin.ned.from_geodetic(geo))
}

fn local_samples(t: &Topic, origin: Option<&Origin>) -> Option<Vec<Local>> {
    let times = sample_times(t)?;
    let col3 = |a: &str, b: &str, c: &str| Some([t.col(a)?, t.col(b)?, t.col(c)?]);
    let r = col3("x", "y", "z");
    let v = col3("vx", "vy", "vz");
    let get = |c: [&[f64]; 3], k: usize| Some([*c[0].get(k)?, *c[1].get(k)?, *c[2].get(k)?]);
    let out = (0..times.len())
        .filter(|&k| times[k] > 0.0)
        .map(|k| {
            let pos_ok = flag(t, "xy_valid", k) && flag(t, "z_valid", k) && flag(t, "z_global", k);
            let pos = origin
                .filter(|_| pos_ok)
                .and_then(|o| origin_offset(t, k, o))
                .and_then(|off| Some(crate::math::add(get(r?, k)?, off)));
            let vel_ok = flag(t, "v_xy_valid", k) && flag(t, "v_z_valid", k);
            let vel = v.filter(|_| vel_ok).and_then(|v| get(v, k));
            let finite = |x: Option<V3>| x.filter(|x| x.iter().all(|v| v.is_finite()));
            (times[k], finite(pos), finite(vel))
        })
        .collect();
    Some(out)
}

/// Linear interpolation of the samples' `pick`ed vector at `t`, between two samples that
/// both have it, at most [`MAX_SPAN_US`] apart.
fn interpolate(samples: &[Local], t: f64, pick: fn(&Local) -> Option<V3>) -> Option<V3> {
    let k = samples.partition_point(|s| s.0 < t);
    let b = samples.get(k)?;
    if b.0 == t {
        return pick(b);
    }
    let a = samples.get(k.checked_sub(1)?)?;
    let (va, vb) = (pick(a)?, pick(b)?);
    if b.0 - a.0 > MAX_SPAN_US {
        return None;
    }
    let w = (t - a.0) / (b.0 - a.0);
    Some([0, 1, 2].map(|i| va[i] + w * (vb[i] - va[i])))
}

/// The reference table (times relative to `t0_us`, in seconds) and whether it has a
/// local position topic; `None` when the log has no onboard attitude.
pub fn table(topics: &Topics, t0_us: f64, origin: Option<&Origin>) -> Option<Table> {
    let att = attitude(topics)?;
    let mut local = topics
        .get("vehicle_local_position")
        .and_then(|t| local_samples(t, origin));
    if let Some(l) = &mut local {
        l.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    let mut columns: Vec<String> = (0..4).map(|i| format!("q_{i}")).collect();
    if local.is_some() {
        columns.extend((0..3).map(|i| format!("r_{i}")));
        columns.extend((0..3).map(|i| format!("v_{i}")));
    }
    let mut table = Table::new(columns);
    for (t, q) in att {
        let mut row = q.to_vec();
        if let Some(l) = &local {
            let nan = [f64::NAN; 3];
            row.extend(interpolate(l, t, |s| s.1).unwrap_or(nan));
            row.extend(interpolate(l, t, |s| s.2).unwrap_or(nan));
        }
        table.t.push((t - t0_us) * 1e-6);
        table.rows.push(row);
    }
    Some(table)
}

/// Every field [`table`] reads, per topic.
pub const FIELDS: &[(&str, &[&str])] = &[
    (
        "vehicle_attitude",
        &[
            "timestamp",
            "timestamp_sample",
            "q[0]",
            "q[1]",
            "q[2]",
            "q[3]",
        ],
    ),
    (
        "vehicle_local_position",
        &[
            "timestamp",
            "timestamp_sample",
            "x",
            "y",
            "z",
            "vx",
            "vy",
            "vz",
            "xy_valid",
            "z_valid",
            "v_xy_valid",
            "v_z_valid",
            "ref_lat",
            "ref_lon",
            "ref_alt",
            "xy_global",
            "z_global",
        ],
    ),
];
