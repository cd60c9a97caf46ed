//! `estc import ulog`: a PX4 flight log (ULog) to estc's own files.
//!
//! - `log.csv` (the sensor log of [`crate::log`]): `gyro` [rad/s], `accel` [m/s²] in
//!   body axes (FRD, MODEL.md's body frame), `mag` divided by the median field norm of
//!   the log (a unit field, as the shipped specs' `m_ned` and `mag` variance assume),
//!   `gps_pos` [m] in NED about the first 3-D fix through ECEF on WGS-84
//!   ([`crate::geodesy`]) and `gps_vel` [m/s] in NED; topics and fields in
//!   [`sensors`]. Times are seconds since the first gyro sample (`t = 0`), each sample at
//!   its own sample time; samples before it are dropped.
//! - `reference.csv`: the onboard attitude and local position ([`reference`]) in the
//!   estimate file's column names, on the same time axis.
//! - `run.toml`: a run config with the field direction `m_ned` estimated from the log
//!   ([`field`]), for `estc run SPEC --log log.csv --config run.toml`.
//!
//! Only the IMU is required (`sensor_combined` or `vehicle_imu`): a log without it is an
//! error listing the topics it has; without a magnetometer or GPS the import says so and
//! writes the rest. Reading is in [`read`]: unreadable, non-ULog, corrupt or truncated
//! files are errors naming the file.

pub mod field;
pub mod read;
pub mod reference;
pub mod sensors;
#[cfg(test)]
mod tests;

use std::fmt;
use std::path::{Path, PathBuf};

use crate::geodesy::{Geodetic, LocalNed};
use crate::log::{FileError, SensorLog, Table};
use crate::math::{norm, scale};
use crate::text::sig;
use field::Field;
use read::Broken;
use sensors::{Fix, Timed};

/// One sensor of the imported log.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorSummary {
    pub name: &'static str,
    pub topic: &'static str,
    pub count: usize,
    /// Mean rate [Hz]: (count − 1) / span.
    pub rate_hz: f64,
}

/// What an import found, for the user and the tests.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Summary {
    pub sensors: Vec<SensorSummary>,
    /// The seconds from the first to the last gyro sample.
    pub duration: f64,
    /// The median magnetometer norm the field was divided by [gauss].
    pub mag_scale: Option<f64>,
    /// The NED origin: the first 3-D fix.
    pub origin: Option<Geodetic>,
    pub reference_rows: usize,
    /// How the data section ended, when not cleanly (read with `partial`).
    pub broken: Option<Broken>,
    /// Missing topics and other remarks.
    pub notes: Vec<String>,
}

/// An imported log.
#[derive(Clone, Debug)]
pub struct Import {
    pub log: SensorLog,
    pub reference: Option<Table>,
    pub field: Option<Field>,
    pub summary: Summary,
}

fn reason(file: &Path, r: impl fmt::Display) -> FileError {
    FileError {
        file: file.to_path_buf(),
        line: 0,
        reason: r.to_string(),
    }
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    v.retain(|x| x.is_finite());
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied()
}

/// Adds `samples` as sensor `name` (times relative to `t0` in seconds; earlier ones
/// dropped) and summarises them.
fn add(
    log: &mut SensorLog,
    name: &'static str,
    topic: &'static str,
    samples: &Timed,
    t0: f64,
) -> SensorSummary {
    let mut times = Vec::new();
    for &(t_us, v) in samples {
        let t = (t_us - t0) * 1e-6;
        if t >= 0.0 {
            log.push(t, name, v);
            times.push(t);
        }
    }
    let span = match (times.first(), times.last()) {
        (Some(a), Some(b)) => b - a,
        _ => 0.0,
    };
    let count = times.len();
    SensorSummary {
        name,
        topic,
        count,
        rate_hz: if span > 0.0 {
            (count - 1) as f64 / span
        } else {
            f64::NAN
        },
    }
}

/// Reads `file` and converts it (see the module documentation). With `partial`, a log
/// whose data section ends in a broken record gives the messages before it.
pub fn import(file: &Path, partial: bool) -> Result<Import, FileError> {
    let wanted: Vec<(&str, &[&str])> = sensors::FIELDS
        .iter()
        .chain(reference::FIELDS)
        .copied()
        .collect();
    let (topics, broken) = read::read_topics(file, &wanted, partial)?;
    let (gyro, accel, imu_topic) = sensors::imu(&topics).map_err(|e| reason(file, e))?;
    let t0 = gyro
        .iter()
        .map(|s| s.0)
        .min_by(f64::total_cmp)
        .ok_or_else(|| reason(file, format!("`{imu_topic}` has no finite gyro sample")))?;
    let mut log = SensorLog::default();
    let mut summary = Summary {
        broken,
        ..Summary::default()
    };
    summary
        .sensors
        .push(add(&mut log, "gyro", imu_topic, &gyro, t0));
    summary
        .sensors
        .push(add(&mut log, "accel", imu_topic, &accel, t0));
    summary.duration = log.of("gyro").last().map_or(0.0, |s| s.t);
    if let Some(note) = gyro_gap_note(&log) {
        summary.notes.push(note);
    }
    let attitude = reference::attitude(&topics);
    let field = match sensors::mag(&topics) {
        Some((mag, topic)) => {
            let kept = mag.iter().filter(|s| s.0 >= t0);
            let m_scale = median(kept.map(|s| norm(s.1)).collect()).filter(|s| *s > 0.0);
            let unit: Timed = match m_scale {
                Some(s) => mag.iter().map(|&(t, v)| (t, scale(v, 1.0 / s))).collect(),
                None => mag.clone(),
            };
            summary.mag_scale = m_scale;
            summary.sensors.push(add(&mut log, "mag", topic, &unit, t0));
            field::estimate(&gyro, &accel, &unit, attitude.as_deref())
        }
        None => {
            summary.notes.push(sensors::missing(
                &topics,
                "magnetometer (`vehicle_magnetometer`, `sensor_combined.magnetometer_ga` or \
                 `sensor_mag`): no `mag` rows, the filter's yaw is unobserved",
            ));
            None
        }
    };
    let origin = add_gps(&mut log, &mut summary, &topics, t0);
    log.sort_by_time();
    let reference = reference::table(&topics, t0, origin.as_ref());
    match &reference {
        Some(r) => summary.reference_rows = r.t.len(),
        None => summary
            .notes
            .push("no `vehicle_attitude`: no reference.csv".to_owned()),
    }
    Ok(Import {
        log,
        reference,
        field,
        summary,
    })
}

/// A gyro dropout longer than this is noted [s].
const NOTED_GAP: f64 = 1.0;

/// A note on the longest gap between gyro samples, when over [`NOTED_GAP`].
fn gyro_gap_note(log: &SensorLog) -> Option<String> {
    let times: Vec<f64> = log.of("gyro").map(|s| s.t).collect();
    let (at, gap) = times
        .windows(2)
        .map(|w| (w[0], w[1] - w[0]))
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    (gap > NOTED_GAP).then(|| {
        format!(
            "the gyro has a gap of {} s after t = {} s: `estc run` stops at a gap longer \
             than its `max_gap` (2 s by default, up to 60 s in the run config)",
            sig(gap, 3),
            sig(at, 6)
        )
    })
}

/// Adds the GPS rows (origin: the first fix at or after the first gyro sample); the
/// origin for the reference's local position.
fn add_gps(
    log: &mut SensorLog,
    summary: &mut Summary,
    topics: &read::Topics,
    t0: f64,
) -> Option<reference::Origin> {
    let Some((fixes, topic)) = sensors::gps(topics) else {
        summary.notes.push(
            "no 3-D GPS fix (`vehicle_gps_position`, `sensor_gps`): no `gps_pos`/`gps_vel` rows"
                .to_owned(),
        );
        return None;
    };
    let fixes: Vec<Fix> = fixes.into_iter().filter(|f| f.t_us >= t0).collect();
    let first = *fixes.first()?;
    let ned = LocalNed::new(first.geo);
    let pos: Timed = fixes
        .iter()
        .map(|f| (f.t_us, ned.from_geodetic(f.geo)))
        .collect();
    let vel: Timed = fixes
        .iter()
        .filter_map(|f| Some((f.t_us, f.vel?)))
        .collect();
    summary.sensors.push(add(log, "gps_pos", topic, &pos, t0));
    summary.sensors.push(add(log, "gps_vel", topic, &vel, t0));
    summary.origin = Some(first.geo);
    let geoid_offset = if first.msl.is_finite() {
        first.geo.h - first.msl
    } else {
        0.0
    };
    Some(reference::Origin { ned, geoid_offset })
}

/// The run config the import writes: the field direction for the filters' `m_ned` and,
/// for a log without GPS, the acceleration state pinned to zero (`q_a = 0`, `a`'s
/// initial variance 1e-6): with nothing observing position or velocity, the tracking
/// filters' acceleration (a random walk) trades against the tilt — the accelerometer
/// reads `C(q)(a − g)`, which a tilt and a horizontal acceleration explain alike — and
/// the attitude wanders along that unobservable direction (on the bench log, 140° RMS
/// after 20 s with the spec's own `a` tuning; 0.13° pinned). Pinned, the filter is an
/// AHRS: the accelerometer is the gravity reference, motion's accelerations are noise
/// that the innovation gates reject when large. (The shipped AHRS spec is that filter
/// without the position states; [`ahrs_config`] is its config.)
pub fn run_config(field: Option<&Field>, gps: bool) -> String {
    let mut out = String::from("# estc run config written by `estc import ulog` for this log\n");
    let mut params = Vec::new();
    match field {
        Some(f) => params.push(format!(
            "# the field direction from {} ({} samples at rest)\n{}",
            f.source,
            f.rest_samples,
            m_ned_line(f)
        )),
        None => out.push_str("# no magnetometer: the spec's m_ned is kept\n"),
    }
    if !gps {
        params.push(
            "# no GPS: the acceleration state pinned to zero (an AHRS: the accelerometer is \
             the gravity reference)\nq_a = 0.0"
                .to_owned(),
        );
    }
    if !params.is_empty() {
        out.push_str(&format!("[params]\n{}\n", params.join("\n")));
    }
    if !gps {
        out.push_str("[init_var]\na = 1e-6\n");
    }
    out.push_str(ALIGN);
    out
}

/// The import's configs start the attitude where the log's first samples put it
/// ([`crate::align`]): a logged vehicle points anywhere, the specs start at the identity.
const ALIGN: &str = "# the initial attitude from the first 0.5 s of accelerometer and \
                     magnetometer\n[align]\nseconds = 0.5\n";

/// The run config for the AHRS spec (`estimator-spec/specs/ahrs.est`) the import writes
/// beside `run.toml` for a log without GPS (`ahrs.toml`): the field direction only —
/// the AHRS has no acceleration state to pin.
pub fn ahrs_config(field: Option<&Field>) -> String {
    let mut out = String::from(
        "# estc run config written by `estc import ulog` for this log, for the AHRS spec\n",
    );
    match field {
        Some(f) => out.push_str(&format!(
            "[params]\n# the field direction from {} ({} samples at rest)\n{}\n",
            f.source,
            f.rest_samples,
            m_ned_line(f)
        )),
        None => out.push_str("# no magnetometer: the spec's m_ned is kept\n"),
    }
    out.push_str(ALIGN);
    out
}

/// `m_ned = [x, y, z]`, as a run config takes it.
pub fn m_ned_line(f: &Field) -> String {
    let v: Vec<String> = f.m_ned.iter().map(|x| sig(*x, 6)).collect();
    format!("m_ned = [{}]", v.join(", "))
}

/// Writes `log.csv`, `reference.csv` (when the log has an onboard attitude), `run.toml`
/// and, without GPS, `ahrs.toml` into `dir`, each whole or not at all, none over
/// `input`. The paths.
pub fn write(import: &Import, dir: &Path, input: &Path) -> Result<Vec<PathBuf>, String> {
    let files = [
        dir.join("log.csv"),
        dir.join("reference.csv"),
        dir.join("run.toml"),
        dir.join("ahrs.toml"),
    ];
    for f in &files {
        crate::atomic::refuse_overwriting_inputs(f, &[("the ULog file", input)])?;
    }
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let [log, reference, config, ahrs] = files;
    crate::log::write_log(&log, &import.log)?;
    let mut written = vec![log];
    if let Some(r) = &import.reference {
        crate::log::write_table(&reference, r)?;
        written.push(reference);
    }
    let gps = import.summary.origin.is_some();
    crate::atomic::write_bytes(&config, run_config(import.field.as_ref(), gps).as_bytes())?;
    written.push(config);
    if !gps {
        crate::atomic::write_bytes(&ahrs, ahrs_config(import.field.as_ref()).as_bytes())?;
        written.push(ahrs);
    }
    Ok(written)
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{:.1} s of IMU data", self.duration)?;
        for s in &self.sensors {
            writeln!(
                f,
                "  {:<8} {:>7} samples, {:>6.1} Hz  (`{}`)",
                s.name, s.count, s.rate_hz, s.topic
            )?;
        }
        if let Some(m) = self.mag_scale {
            writeln!(f, "  mag divided by its median norm, {} gauss", sig(m, 4))?;
        }
        if let Some(o) = self.origin {
            writeln!(
                f,
                "  NED origin (first fix): {}°, {}°, {} m (WGS-84)",
                sig(o.lat.to_degrees(), 9),
                sig(o.lon.to_degrees(), 9),
                sig(o.h, 6)
            )?;
        }
        if let Some(b) = &self.broken {
            writeln!(
                f,
                "warning: {}: imported what came before it",
                read::broken_what(b)
            )?;
        }
        for n in &self.notes {
            writeln!(f, "note: {n}")?;
        }
        Ok(())
    }
}

impl fmt::Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "field direction from {} over {} samples at rest: dip {:.2}°, declination {:.2}°",
            self.source, self.rest_samples, self.dip_deg, self.declination_deg
        )?;
        if let (Some(g), Some(a)) = (self.dip_gravity_deg, self.dip_attitude_deg) {
            writeln!(
                f,
                "  (dip from gravity and the field alone: {g:.2}°; through the onboard attitude: {a:.2}°)"
            )?;
        }
        writeln!(f, "for the run config ([params]):\n{}", m_ned_line(self))
    }
}
