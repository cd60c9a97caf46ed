//! The run loop of the report's Figure 6, generic over every generated filter: predict at
//! each IMU tick, fuse each measurement row as its sample arrives (in time order), under
//! the row mask, the fusion schedule, state inhibition, the plausibility bound and the
//! innovation gate; keep per-row statistics (accepted, rejected by reason, mean normalised
//! innovation squared).
//!
//! [`RunConfig`] is the TOML file of `estc run --config` (parsed and checked in
//! [`crate::config`]):
//!
//! ```toml
//! tick = "gyro"                    # the sensor whose samples are the IMU ticks
//! timing = "at_arrival"            # or "at_last_tick": see [`Timing`]
//! max_gap = 2.0                    # the longest span predicted over [s], ≤ 60
//! gate_timeout = 5.0               # gated this long [s], a measurement's gate reopens
//! disable = ["gyro_z", "accel_z"]  # rows or whole measurements not fused
//! inhibit = ["b_g"]                # state blocks or elements frozen (gain forced to 0)
//! [params]                         # any Params field: spec parameters, q_<block>
//! m_ned = [0.454, 0.0, 0.891]      # (noise density), r_<measurement> (variance),
//! r_mag = 2e-3                     # gate_<measurement>; a single number fills a block,
//! S_a = [1, 0, 0, 0, 1, 0, 0, 0, 1] # a matrix is a flat list, row-major
//! [init]                           # initial state, by block or element
//! q = [1, 0, 0, 0]                 # (a quaternion is normalised; zero is refused)
//! [init_var]                       # initial variances (diagonal of P0)
//! b_g = 1e-3
//! [gate]                           # innovation gates γ (ν² > γ·s rejects), by measurement
//! mag = 16.0
//! [bound]                          # plausibility: |y| above it is "out of range"
//! gyro = 35.0                      # (defaults in [`crate::plausible`])
//! [schedule]                       # decimation: fused when (tick + phase) % every == 0
//! accel_x = { every = 3, phase = 0 }
//! [delay]                          # seconds a measurement's samples arrive after their
//! gps_pos = 0.2                    # time (overrides the spec's `delay`): fused at their
//! gps_vel = 0.2                    # own time ([`late`]), 0 fuses at arrival
//! [feed]                           # a measurement fed by another log sensor than its
//! gps_pos_delayed = "gps_pos"      # name's (that sensor then feeds only it)
//! [align]                          # the initial attitude from the first `seconds` of
//! seconds = 0.5                    # accelerometer and magnetometer ([`crate::align`];
//! accel = "accel"                  # these are the defaults, `[align]` alone is enough;
//! mag = "mag"                      # also `field = "m_ned"`, the NED field parameter,
//! state = "q"                      # and the quaternion state set)
//! ```
//!
//! and, before any table, the IMU rate handling ([`crate::imu`]):
//!
//! ```toml
//! imu = "scale"                    # or "average" or "per_sample"
//! imu_period = 0.04                # the period the spec's IMU variances are per sample of
//! imu_sensors = ["gyro", "accel"]  # the IMU sensors (and the tick sensor)
//! ```
//!
//! Checks, each error naming the config file, line, column and key: every number finite
//! (`inf` only for a gate or a bound: none), variances (`r_*`) and initial variances > 0,
//! noise densities (`q_*`) ≥ 0, gates and bounds > 0, `every ≥ 1`, `0 < max_gap ≤ 60`,
//! delays in [0, 5] s (not on an averaged sensor nor the tick), `0 < imu_period ≤ 1`, a
//! quaternion state non-zero; names must exist in the filter, lists have the block's length.
//!
//! A `compass` measurement (heading-only magnetometer, `estimator_core::compass`) takes
//! the log's 3-axis samples of its name: before each, the loop sets the spec's attitude
//! input to the current attitude and fuses the yaw error the sample measures (missing
//! when the field has no horizontal part).
//!
//! Limits of a run (it never loops without end, nor ends with exit 0 on a broken state):
//! - a span of `dt` between the filter's time and the next tick (or measurement fused at
//!   arrival) is predicted in `⌈dt / 0.1 s⌉` equal steps ([`MAX_STEP`]); a span longer
//!   than `max_gap` (default [`DEFAULT_MAX_GAP`] = 2 s, at most [`MAX_GAP_LIMIT`] = 60 s)
//!   stops the run with `log:line: a gap of N s between samples (…) exceeds the limit of
//!   M s` — a far-off timestamp (1e300) or an IMU dropout is an error at its line, never
//!   millions of predictions, nor the negative variances of a 1,000 s prediction;
//! - after every sample the state and the diagonal of P must be finite and the variances
//!   non-negative ([`health`]): otherwise the run stops at that sample's line, naming the
//!   element, and no estimate file is written;
//! - a row whose `|y|` exceeds its measurement's bound is not fused and counted "range";
//! - a measurement with a row whose every sample has been gated for `gate_timeout`
//!   seconds (default 5 s, `inf`: never) has its gate reopened until that row fits again: the filter
//!   recovers from a lock-out instead of rejecting its aiding for ever ([`crate::lockout`];
//!   the rows so fused are counted "reopened").
//!
//! Samples are taken in time order (the file order kept for equal times), so a log need
//! not be sorted: a sample out of order is fused at its time. A delayed measurement's
//! sample is taken when it arrives and fused at its own time ([`late`]).

use std::fmt;
use std::path::Path;

use serde::Deserialize;

use crate::align::Aligned;
use crate::config::Imu;
pub use crate::config::{ConfigError, Every, Plan, RunConfig, Values};
use crate::filter::{estimate_columns_of, variance_columns, DynFilter, Innovation, Reject};
use crate::imu::{
    average_sensor, median_interval, variance_scale, Averaged, ImuMode, SensorAverage,
};
use crate::lockout::{GateOutcome, GateWatch};
use crate::log::{FileError, Sample, SensorLog, Table};
use crate::spec::Compass;
use crate::text::num;

mod late;

/// One IMU sensor of a run ([`crate::imu`]): its median rate, the factor its variance
/// was scaled by (`scale`; 1 otherwise) and what averaging did (`average`).
#[derive(Clone, Debug, PartialEq)]
pub struct ImuSensor {
    pub name: String,
    pub mode: ImuMode,
    /// The spec's period [s].
    pub period: f64,
    /// Samples per second (median interval), `NaN` with fewer than two samples.
    pub rate: f64,
    pub scale: f64,
    pub average: Option<SensorAverage>,
}

impl fmt::Display for ImuSensor {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let rate = crate::text::sig(self.rate, 4);
        let period = num(self.period);
        match &self.average {
            Some(a) => write!(
                f,
                "`{}` at {rate} Hz averaged over the spec's period of {period} s: {} samples \
                 into {}",
                self.name, a.samples, a.averages
            ),
            None => write!(
                f,
                "`{}` at {rate} Hz, the spec's period {period} s: its variance ×{} (the \
                 spec's is per sample of the period)",
                self.name,
                crate::text::sig(self.scale, 4)
            ),
        }
    }
}

/// What happened to one measurement row over a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RowStats {
    pub name: String,
    pub accepted: u64,
    /// `NaN` in the log (a missing axis): not offered to the filter.
    pub missing: u64,
    /// Not due in the schedule.
    pub not_due: u64,
    /// Above the measurement's plausibility bound ([`crate::plausible`]): not offered.
    pub out_of_range: u64,
    pub non_finite: u64,
    pub non_positive_variance: u64,
    /// Rejected by the health check (a variance would turn negative).
    pub negative_variance: u64,
    pub gated: u64,
    /// Accepted outside the gate while it was reopened after a lock-out
    /// ([`crate::lockout`]; also counted in `accepted`).
    pub reopened: u64,
    pub disabled: u64,
    /// Delayed samples older than the fusion horizon ([`late`]): not fused.
    pub late: u64,
    /// Sum of `ν²/s` over the accepted samples.
    pub nis_sum: f64,
}

impl RowStats {
    /// Mean normalised innovation squared of the accepted samples (`NaN` if none).
    pub fn mean_nis(&self) -> f64 {
        if self.accepted == 0 {
            f64::NAN
        } else {
            self.nis_sum / self.accepted as f64
        }
    }

    /// Counts one update's outcome.
    fn count(&mut self, r: Result<Innovation, Reject>) {
        match r {
            Ok(i) => {
                self.accepted += 1;
                self.nis_sum += i.nu * i.nu / i.s;
            }
            Err(Reject::Gate) => self.gated += 1,
            Err(Reject::Disabled) => self.disabled += 1,
            Err(Reject::NonFiniteMeasurement) => self.non_finite += 1,
            Err(Reject::OutOfRange) => self.out_of_range += 1,
            Err(Reject::NonPositiveVariance) => self.non_positive_variance += 1,
            Err(Reject::NegativeVariance) => self.negative_variance += 1,
        }
    }
}

/// The outcome of a run.
#[derive(Clone, Debug, Default)]
pub struct RunResult {
    /// One row per IMU tick: the state then the diagonal of P (no rows from
    /// [`run_into`], which hands them to its sink).
    pub estimates: Table,
    pub rows: Vec<RowStats>,
    /// Sensors of the log that the filter has no measurement or input for, with counts.
    pub ignored: Vec<(String, u64)>,
    pub ticks: u64,
    /// Calls of the filter's `predict` (each span is split in steps of at most
    /// [`MAX_STEP`]; re-predictions after a late sample included).
    pub predictions: u64,
    /// What the run did with each IMU sensor of the log ([`crate::imu`]).
    pub imu: Vec<ImuSensor>,
    /// Delayed samples fused at their own time, and the samples fused again after them
    /// to bring the estimate back to the present ([`late`]).
    pub late_fused: u64,
    pub replayed: u64,
    /// The initial attitude found by `[align]` ([`crate::align`]).
    pub aligned: Option<Aligned>,
}

impl fmt::Display for RunResult {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(a) = &self.aligned {
            writeln!(f, "{a}")?;
        }
        writeln!(
            f,
            "{:<14}{:>9}{:>9}{:>9}{:>7}{:>8}{:>8}{:>9}{:>8}{:>10}",
            "row",
            "accepted",
            "gated",
            "reopened",
            "range",
            "other",
            "missing",
            "disabled",
            "not due",
            "mean NIS"
        )?;
        for r in &self.rows {
            writeln!(
                f,
                "{:<14}{:>9}{:>9}{:>9}{:>7}{:>8}{:>8}{:>9}{:>8}{:>10.3}",
                r.name,
                r.accepted,
                r.gated,
                r.reopened,
                r.out_of_range,
                r.non_finite + r.non_positive_variance + r.negative_variance,
                r.missing,
                r.disabled,
                r.not_due,
                r.mean_nis()
            )?;
        }
        for (s, n) in &self.ignored {
            writeln!(
                f,
                "ignored: {n} samples of `{s}` (no such measurement or input)"
            )?;
        }
        for i in &self.imu {
            let changed =
                i.scale > 1.0 || i.average.as_ref().is_some_and(|a| a.averages < a.samples);
            if changed {
                writeln!(f, "imu: {i}")?;
            }
        }
        if self.late_fused > 0 {
            writeln!(
                f,
                "delayed: {} samples fused at their own time, {} samples fused again after them",
                self.late_fused, self.replayed
            )?;
        }
        for r in self.rows.iter().filter(|r| r.late > 0) {
            writeln!(
                f,
                "late: {} samples of `{}` older than the fusion horizon, not fused",
                r.late, r.name
            )?;
        }
        Ok(())
    }
}

/// Where in the log a run stopped: the sample's file line (0 when not read from a file)
/// and time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct At {
    pub line: usize,
    pub t: f64,
}

/// Why a run stopped, and at which sample when it is tied to one.
#[derive(Clone, Debug, PartialEq)]
pub struct RunError {
    pub at: Option<At>,
    pub reason: String,
}

impl RunError {
    /// The error as a [`FileError`] of the log file it was read from.
    pub fn in_file(&self, log: &Path) -> FileError {
        FileError {
            file: log.to_path_buf(),
            line: self.at.map_or(0, |a| a.line),
            reason: self.reason.clone(),
        }
    }
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.at {
            Some(At { line, .. }) if line > 0 => write!(f, "line {line}: {}", self.reason),
            _ => f.write_str(&self.reason),
        }
    }
}

impl std::error::Error for RunError {}

impl From<RunError> for String {
    fn from(e: RunError) -> String {
        e.to_string()
    }
}

/// Where a log sensor goes.
#[derive(Clone, Copy, Debug)]
enum Route {
    /// Measurement `meas` (an index into the filter's `measurements()`), rows `first..first + len`.
    Rows {
        meas: usize,
        first: usize,
        len: usize,
    },
    Input {
        offset: usize,
        len: usize,
    },
    Ignored,
}

/// The longest prediction step: a gap in the log is bridged by equal steps no longer
/// than this, so the Euler step of the attitude stays accurate.
pub const MAX_STEP: f64 = 0.1;

/// The longest span the filter predicts over, by default [s]: an IMU dropout of more
/// than 2 s (50 ticks at 25 Hz) stops the run (config `max_gap`).
pub const DEFAULT_MAX_GAP: f64 = 2.0;

/// The largest `max_gap` a config may set [s]: a span costs at most
/// `⌈MAX_GAP_LIMIT / MAX_STEP⌉` = 600 predictions.
pub const MAX_GAP_LIMIT: f64 = 60.0;

/// When a measurement between two IMU ticks is fused.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Timing {
    /// Predict to the sample's time first (a partial step; the next tick predicts the
    /// rest): no staleness, the same number of full predictions.
    #[default]
    AtArrival,
    /// Fuse against the state of the last tick (the report's Figure 6 as drawn).
    AtLastTick,
}

/// The number of equal steps of at most [`MAX_STEP`] that bridge `dt`, or `None` when
/// `dt` exceeds `max_gap` (or is not a number): never more than `⌈max_gap / MAX_STEP⌉`.
pub fn steps_for(dt: f64, max_gap: f64) -> Option<u64> {
    if dt.is_nan() || dt > max_gap {
        return None;
    }
    if dt <= 0.0 {
        return Some(0);
    }
    let steps = (dt / MAX_STEP).ceil().max(1.0);
    // `dt ≤ max_gap ≤ MAX_GAP_LIMIT` in a checked plan; the cast saturates otherwise.
    Some(steps as u64)
}

/// The first sign that `f` is broken: a non-finite state element, or a variance that is
/// not finite or is negative.
pub fn health(f: &dyn DynFilter) -> Result<(), String> {
    let names = f.state_names();
    for (i, x) in f.state().iter().enumerate() {
        if !x.is_finite() {
            let n = names.get(i).copied().unwrap_or("?");
            return Err(format!("the state element `{n}` is {x}"));
        }
    }
    for (i, n) in names.iter().enumerate() {
        let v = f.variance(i);
        if !v.is_finite() {
            return Err(format!("the variance of `{n}` (var_{n}) is {v}"));
        }
        if v < 0.0 {
            return Err(format!(
                "the variance of `{n}` (var_{n}) is negative ({})",
                num(v)
            ));
        }
    }
    Ok(())
}

/// The tick sensor's index in the log.
fn tick_sensor(log: &SensorLog, tick: Option<&str>) -> Result<usize, RunError> {
    let find = |name: &str| log.sensors.iter().position(|s| s == name);
    let found = match tick {
        Some(t) => {
            find(t).ok_or_else(|| format!("the log has no `{t}` samples to tick the filter"))
        }
        None => find("gyro").or_else(|| find("accel")).ok_or_else(|| {
            "the log has neither `gyro` nor `accel` samples to tick the filter (name the \
             tick sensor with `tick = \"…\"` in the run config)"
                .to_owned()
        }),
    };
    found.map_err(|reason| RunError { at: None, reason })
}

/// Where each log sensor goes in `f`: the measurement it feeds (`[feed]`), else the
/// measurement of its name unless another sensor feeds that one, else the input of its
/// name.
fn routes(
    f: &dyn DynFilter,
    log: &SensorLog,
    feed: &[Option<String>],
) -> Result<Vec<Route>, RunError> {
    let meas = f.measurements();
    let inputs = f.inputs();
    let fed_by = |k: usize| feed.get(k).and_then(Option::as_deref);
    let mut out = Vec::with_capacity(log.sensors.len());
    for s in &log.sensors {
        let fed = (0..meas.len()).find(|&k| fed_by(k) == Some(s.as_str()));
        let named = meas
            .iter()
            .position(|m| m.name == *s)
            .filter(|&k| fed_by(k).is_none());
        let r = if let Some(k) = fed.or(named) {
            Route::Rows {
                meas: k,
                first: meas[k].offset,
                len: meas[k].len,
            }
        } else if let Some(i) = inputs.iter().find(|i| i.name == *s) {
            Route::Input {
                offset: i.offset,
                len: i.len,
            }
        } else {
            Route::Ignored
        };
        if let Route::Rows { len, .. } | Route::Input { len, .. } = r {
            if len > 3 {
                return Err(RunError {
                    at: None,
                    reason: format!("`{s}` has {len} elements; a log row carries 3"),
                });
            }
        }
        out.push(r);
    }
    Ok(out)
}

/// The state of one run over the samples in time order.
struct Loop<'a> {
    f: &'a mut dyn DynFilter,
    plan: &'a Plan,
    /// The state of each variance column of the estimate ([`variance_columns`]).
    var_states: Vec<usize>,
    routes: Vec<Route>,
    tick_id: usize,
    u: Vec<f64>,
    /// The last tick's time, and the filter's time (later when predicted to a sample)
    /// with the line of the sample that set it.
    t_tick: Option<f64>,
    t_filter: f64,
    line_filter: usize,
    emitted: bool,
    tick: u64,
    ignored: Vec<u64>,
    result: RunResult,
    /// The estimate row being emitted (reused: no allocation per tick).
    row: Vec<f64>,
    /// Per measurement, its gate's parameter (`gate_<m>`); per row, its lock-out watch.
    gate_params: Vec<String>,
    watch: Vec<GateWatch>,
    /// A vector update's verdicts (reused).
    verdicts: Vec<Result<Innovation, Reject>>,
    sink: Sink<'a>,
    /// Whether the row statistics count the sample being fused (not while samples are
    /// fused again after a late one).
    counting: bool,
    /// Fusing again after a late sample: no estimate rows are written.
    replaying: bool,
    /// The fusion horizon, when a measurement is delayed.
    horizon: Option<Box<late::Horizon>>,
    observer: &'a mut dyn Observer,
}

/// Watches a run from inside the loop (the consistency checks of
/// [`crate::consistency`]): each tick's filter as its estimate is emitted, and each
/// counted innovation. Both do nothing by default.
pub trait Observer {
    /// The filter at tick time `t` (its estimate row is the one emitted at `t`).
    fn tick(&mut self, _t: f64, _f: &dyn DynFilter) {}
    /// Row `row` fused at `t` with innovation `i` (accepted, and counted in its stats).
    fn innovation(&mut self, _row: usize, _t: f64, _i: Innovation) {}
}

/// The observer that watches nothing.
struct Unobserved;

impl Observer for Unobserved {}

/// Receives each tick's estimate: the time, then the state and the diagonal of P (the
/// columns of [`estimate_columns_of`]).
pub type Sink<'a> = &'a mut dyn FnMut(f64, &[f64]) -> std::io::Result<()>;

impl Loop<'_> {
    fn emit(&mut self, t: f64) -> Result<(), RunError> {
        if self.replaying {
            return Ok(());
        }
        self.observer.tick(t, &*self.f);
        self.row.clear();
        self.row.extend_from_slice(self.f.state());
        let f = &*self.f;
        self.row
            .extend(self.var_states.iter().map(|&i| f.variance(i)));
        (self.sink)(t, &self.row).map_err(|e| RunError {
            at: None,
            reason: format!("cannot write the estimate at t = {} s: {e}", num(t)),
        })
    }

    /// Predicts from the filter's time to the sample's, refusing a span over `max_gap`.
    fn advance_to(&mut self, s: &Sample) -> Result<(), RunError> {
        let dt = s.t - self.t_filter;
        let Some(steps) = steps_for(dt, self.plan.max_gap) else {
            let before = match self.line_filter {
                0 => String::new(),
                l => format!(", line {l}"),
            };
            return Err(RunError {
                at: Some(At {
                    line: s.line,
                    t: s.t,
                }),
                reason: format!(
                    "a gap of {} s between samples (t = {} s{before}, then t = {} s) exceeds \
                     the limit of {} s (`max_gap` in the run config); the run stops here",
                    num(dt),
                    num(self.t_filter),
                    num(s.t),
                    num(self.plan.max_gap)
                ),
            });
        };
        for _ in 0..steps {
            self.f.predict(dt / steps as f64, &self.u);
        }
        self.result.predictions += steps;
        self.t_filter = s.t;
        self.line_filter = s.line;
        Ok(())
    }

    /// Moves time forward for sample `s`: a new tick, or a measurement fused at arrival.
    fn clock(&mut self, s: &Sample, route: Route) -> Result<(), RunError> {
        if s.sensor == self.tick_id {
            match self.t_tick {
                None => {
                    self.t_tick = Some(s.t);
                    self.t_filter = s.t;
                    self.line_filter = s.line;
                }
                Some(tt) if s.t > tt => {
                    self.advance_to(s)?;
                    self.t_tick = Some(s.t);
                    self.tick += 1;
                    self.emitted = false;
                }
                Some(_) => {}
            }
        } else if matches!(route, Route::Rows { .. })
            && self.t_tick.is_some()
            && s.t > self.t_filter
            && self.plan.timing == Timing::AtArrival
        {
            self.advance_to(s)?;
        }
        Ok(())
    }

    fn due(&self, row: usize) -> bool {
        self.plan.schedule.get(row).is_none_or(|e| {
            (self.tick + u64::from(e.phase)).checked_rem(u64::from(e.every)) == Some(0)
        })
    }

    /// Fuses the rows of measurement `k` from sample `s`, with its gate reopened while
    /// one of its rows is locked out ([`crate::lockout`]).
    fn fuse(&mut self, s: &Sample, k: usize, first: usize, len: usize) {
        let plan = self.plan;
        let levelled;
        let s = match plan.compass.get(k).and_then(Option::as_ref) {
            Some(compass) => {
                let bound = plan.bounds.get(k).copied().unwrap_or(f64::INFINITY);
                levelled = self.levelled(s, compass, bound);
                &levelled
            }
            None => s,
        };
        let gamma = self.gate(k);
        let timeout = self.plan.gate_timeout;
        let open = gamma.is_finite()
            && self
                .watch
                .iter_mut()
                .skip(first)
                .take(len)
                .fold(false, |open, w| w.open_at(s.t, timeout) | open);
        if open {
            self.set_gate(k, f64::INFINITY);
        }
        self.fuse_rows(s, k, first, len, gamma, open);
        if open {
            self.set_gate(k, gamma);
        }
    }

    /// A magnetometer sample as the yaw error it measures for the current attitude
    /// (`estimator_core::compass::heading_error`), against the reference field (a
    /// parameter), the attitude input set to the current attitude; missing (`NaN`) when
    /// there is no heading, the largest finite number (out of range for the filter) when
    /// an axis of the field is beyond the measurement's bound.
    fn levelled(&mut self, s: &Sample, compass: &Compass, bound: f64) -> Sample {
        let f = &*self.f;
        let q = f
            .quaternion_blocks()
            .first()
            .and_then(|&(o, n)| f.state().get(o..o + n));
        let input = (0..)
            .map_while(|k| f.input(k))
            .find(|i| i.name == compass.attitude)
            .map(|i| i.offset);
        let (z, q) = match (q, f.param(&compass.reference)) {
            (Some(&[a, b, c, d]), Some(&[x, y, z])) => (
                estimator_core::compass::heading_error([a, b, c, d], s.v, [x, y, z]),
                Some([a, b, c, d]),
            ),
            _ => (None, None),
        };
        if let (Some(q), Some(o)) = (q, input) {
            for (slot, v) in self.u.iter_mut().skip(o).zip(q) {
                *slot = v;
            }
        }
        let z = if s.v.iter().any(|v| v.abs() > bound) {
            f64::MAX
        } else {
            z.unwrap_or(f64::NAN)
        };
        Sample {
            v: [z, f64::NAN, f64::NAN],
            ..*s
        }
    }

    /// The gate `γ` of measurement `k` (infinite: none).
    fn gate(&self, k: usize) -> f64 {
        self.gate_params
            .get(k)
            .and_then(|p| self.f.param(p))
            .and_then(|v| v.first().copied())
            .unwrap_or(f64::INFINITY)
    }

    fn set_gate(&mut self, k: usize, gamma: f64) {
        if let Some(slot) = self
            .gate_params
            .get(k)
            .and_then(|p| self.f.param_mut(p))
            .and_then(|v| v.first_mut())
        {
            *slot = gamma;
        }
    }

    /// Every row due and present through the vector update (P corrected once), otherwise
    /// row by row. The filter itself rejects a value out of its plausibility bound
    /// (`bound_<m>`, set from the plan).
    fn fuse_rows(
        &mut self,
        s: &Sample,
        k: usize,
        first: usize,
        len: usize,
        gamma: f64,
        open: bool,
    ) {
        let ys = &s.v[..len.min(s.v.len())];
        let all_due = ys.len() == len
            && len > 1
            && ys.iter().all(|&y| !y.is_nan())
            && (first..first + len).all(|r| self.due(r));
        self.verdicts.clear();
        self.verdicts.resize(len, Err(Reject::Disabled));
        if all_due
            && self
                .f
                .update_measurement(k, ys, &self.u, &mut self.verdicts)
        {
            for j in 0..len {
                let verdict = self.verdicts[j];
                self.count(first + j, s.t, verdict, gamma, open);
            }
            return;
        }
        for (j, &y) in ys.iter().enumerate() {
            let row = first + j;
            let due = self.due(row);
            let counting = u64::from(self.counting);
            let Some(st) = self.result.rows.get_mut(row) else {
                continue;
            };
            if !due {
                st.not_due += counting;
            } else if y.is_nan() {
                st.missing += counting;
            } else {
                let verdict = self.f.update_row(row, y, &self.u);
                self.count(row, s.t, verdict, gamma, open);
            }
        }
    }

    /// Counts row `row`'s verdict at `t`, against the gate `gamma` when it was `open`,
    /// and watches the row for a lock-out.
    fn count(
        &mut self,
        row: usize,
        t: f64,
        verdict: Result<Innovation, Reject>,
        gamma: f64,
        open: bool,
    ) {
        let Some(st) = self.result.rows.get_mut(row) else {
            return;
        };
        let mut outcome = GateOutcome::default();
        match verdict {
            Ok(i) if i.nu * i.nu <= gamma * i.s => outcome.fitted = true,
            Ok(_) if open => {
                st.reopened += u64::from(self.counting);
                outcome.outside = true;
            }
            Err(Reject::Gate) => outcome.outside = true,
            _ => {}
        }
        if self.counting {
            st.count(verdict);
            if let Ok(i) = verdict {
                self.observer.innovation(row, t, i);
            }
        }
        if let Some(w) = self.watch.get_mut(row) {
            w.record(t, outcome);
        }
    }

    /// Adds the raw values averaging left out as beyond the bound to the rows of the
    /// averaged measurements (`range`); an average with no value on an axis is counted
    /// `missing` when it is fused.
    fn count_averaging(&mut self, imu: &[ImuSensor], log: &SensorLog) {
        for i in imu {
            let Some(a) = &i.average else {
                continue;
            };
            let k = log.sensors.iter().position(|s| *s == i.name);
            if let Some(Route::Rows { first, len, .. }) =
                k.and_then(|k| self.routes.get(k)).copied()
            {
                for (j, &n) in a.out_of_range.iter().enumerate().take(len) {
                    if let Some(st) = self.result.rows.get_mut(first + j) {
                        st.out_of_range += n;
                    }
                }
            }
        }
    }

    /// Writes the last tick's estimate once time moves past it.
    fn emit_due(&mut self, t: f64) -> Result<(), RunError> {
        if let Some(tt) = self.t_tick {
            if t > tt && !self.emitted {
                self.emit(tt)?;
                self.emitted = true;
            }
        }
        Ok(())
    }

    /// A sample as it arrives: a delayed measurement's through the fusion horizon.
    fn arrive(&mut self, s: &Sample) -> Result<(), RunError> {
        let delay = match self.routes.get(s.sensor) {
            Some(Route::Rows { meas, .. }) => self.plan.delays.get(*meas).copied().unwrap_or(0.0),
            _ => 0.0,
        };
        if delay > 0.0 {
            self.late(s, delay)
        } else {
            self.sample(s)
        }
    }

    /// Fuses sample `s` at its time (a new tick predicts first), then checks the filter.
    fn sample(&mut self, s: &Sample) -> Result<(), RunError> {
        self.emit_due(s.t)?;
        if s.sensor == self.tick_id && self.t_tick.is_none_or(|tt| s.t > tt) {
            self.snapshot(s.t);
        }
        let route = self.routes.get(s.sensor).copied().unwrap_or(Route::Ignored);
        self.clock(s, route)?;
        match route {
            Route::Ignored => {
                if let (Some(c), true) = (self.ignored.get_mut(s.sensor), self.counting) {
                    *c += 1;
                }
            }
            Route::Input { offset, len } => {
                // A missing (NaN) axis keeps the input's previous value.
                for (j, v) in s.v.iter().take(len).enumerate() {
                    if let (Some(slot), false) = (self.u.get_mut(offset + j), v.is_nan()) {
                        *slot = *v;
                    }
                }
            }
            Route::Rows { meas, first, len } => self.fuse(s, meas, first, len),
        }
        self.record(s);
        health(&*self.f).map_err(|e| {
            let filter = self.f.name();
            RunError {
                at: Some(At {
                    line: s.line,
                    t: s.t,
                }),
                reason: format!(
                    "after this sample (t = {} s) the `{filter}` filter is broken: {e} \
                     (expected a finite state and finite, non-negative variances); the run \
                     stops here (no estimate written)",
                    num(s.t)
                ),
            }
        })
    }
}

/// Runs `f` over `log` (any order: samples are taken by time, file order kept for equal
/// times) with the [`Plan`] of [`RunConfig::apply`]; the estimates are collected in
/// `RunResult::estimates`. Stops with the sample's line and time at a span longer than
/// `plan.max_gap` or when the state or a variance stops being finite and non-negative.
/// `progress(done, total)` is called now and then.
pub fn run(
    f: &mut dyn DynFilter,
    log: &SensorLog,
    plan: &Plan,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<RunResult, RunError> {
    run_observed(f, log, plan, progress, &mut Unobserved)
}

/// [`run`], with `observer` watching each tick and innovation.
pub fn run_observed(
    f: &mut dyn DynFilter,
    log: &SensorLog,
    plan: &Plan,
    progress: &mut dyn FnMut(usize, usize),
    observer: &mut dyn Observer,
) -> Result<RunResult, RunError> {
    let mut table = Table::new(estimate_columns_of(&*f));
    let mut sink = |t, row: &[f64]| {
        table.t.push(t);
        table.rows.push(row.to_vec());
        Ok(())
    };
    let mut result = run_loop(f, log, plan, progress, &mut sink, observer)?;
    result.estimates = table;
    Ok(result)
}

/// The log's IMU sensors under the plan ([`crate::imu`]): with `scale`, the variance of
/// each IMU measurement multiplied (`r_<m>`, the values before returned to restore
/// after the run); with `average`, the averages in time order (file order for equal
/// times).
struct ImuPlan {
    sensors: Vec<ImuSensor>,
    averaged: Vec<Averaged>,
    /// Per log sensor: replaced by its averages.
    is_averaged: Vec<bool>,
    restore: Vec<(String, Vec<f64>)>,
}

impl ImuPlan {
    fn new(
        f: &mut dyn DynFilter,
        log: &SensorLog,
        order: &[usize],
        routes: &[Route],
        plan: &Plan,
    ) -> Self {
        let mut p = ImuPlan {
            sensors: Vec::new(),
            averaged: Vec::new(),
            is_averaged: vec![false; log.sensors.len()],
            restore: Vec::new(),
        };
        let Some(imu) = &plan.imu else {
            return p;
        };
        for (k, name) in log.sensors.iter().enumerate() {
            if imu.sensors.contains(name) {
                p.sensor(f, log, order, routes, plan, imu, k);
            }
        }
        p.averaged.sort_by(|a, b| {
            a.sample
                .t
                .total_cmp(&b.sample.t)
                .then(a.index.cmp(&b.index))
        });
        p
    }

    #[allow(clippy::too_many_arguments)]
    fn sensor(
        &mut self,
        f: &mut dyn DynFilter,
        log: &SensorLog,
        order: &[usize],
        routes: &[Route],
        plan: &Plan,
        imu: &Imu,
        k: usize,
    ) {
        let dt = median_interval(&log.samples, order, k);
        let meas = match routes.get(k) {
            Some(Route::Rows { meas, .. }) => Some(*meas),
            _ => None,
        };
        let mut s = ImuSensor {
            name: log.sensors[k].clone(),
            mode: imu.mode,
            period: imu.period,
            rate: dt.map_or(f64::NAN, |d| 1.0 / d),
            scale: 1.0,
            average: None,
        };
        match imu.mode {
            ImuMode::Average => {
                let bound = meas.and_then(|m| plan.bounds.get(m).copied());
                let (out, st) = average_sensor(
                    &log.samples,
                    order,
                    k,
                    imu.period,
                    bound.unwrap_or(f64::INFINITY),
                );
                self.averaged.extend(out);
                self.is_averaged[k] = true;
                s.average = Some(st);
            }
            _ => {
                s.scale = dt.map_or(1.0, |d| variance_scale(imu.period, d));
                if let (Some(m), true) = (meas, s.scale > 1.0) {
                    self.scale(f, m, s.scale);
                }
            }
        }
        self.sensors.push(s);
    }

    /// Multiplies measurement `m`'s variance `r_<m>` by `k`, keeping the old value.
    fn scale(&mut self, f: &mut dyn DynFilter, m: usize, k: f64) {
        let Some(name) = f.measurements().get(m).map(|r| format!("r_{}", r.name)) else {
            return;
        };
        if let Some(r) = f.param_mut(&name) {
            self.restore.push((name, r.to_vec()));
            r.iter_mut().for_each(|v| *v *= k);
        }
    }

    /// Puts the scaled variances back.
    fn restore(&self, f: &mut dyn DynFilter) {
        for (name, v) in &self.restore {
            if let Some(r) = f.param_mut(name) {
                r.copy_from_slice(v);
            }
        }
    }
}

/// Every sample of `log` to the loop in time order (`order`), the averaged sensors'
/// averages in their place.
fn feed(
    l: &mut Loop<'_>,
    log: &SensorLog,
    order: &[usize],
    imu: &ImuPlan,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<(), RunError> {
    let total = order.len();
    let mut next_average = imu.averaged.iter().peekable();
    for (k, &si) in order.iter().enumerate() {
        if k % 4096 == 0 {
            progress(k, total);
        }
        let Some(s) = log.samples.get(si) else {
            continue;
        };
        while let Some(a) = next_average.next_if(|a| (a.sample.t, a.index) < (s.t, si)) {
            l.arrive(&a.sample)?;
        }
        if !imu.is_averaged.get(s.sensor).copied().unwrap_or(false) {
            l.arrive(s)?;
        }
    }
    next_average.try_for_each(|a| l.arrive(&a.sample))
}

/// A delayed measurement cannot be the filter's clock.
fn refuse_a_delayed_tick(
    log: &SensorLog,
    routes: &[Route],
    tick_id: usize,
    plan: &Plan,
) -> Result<(), RunError> {
    let Some(Route::Rows { meas, .. }) = routes.get(tick_id) else {
        return Ok(());
    };
    match plan.delays.get(*meas) {
        Some(&d) if d > 0.0 => Err(RunError {
            at: None,
            reason: format!(
                "the tick sensor `{}` is delayed by {} s: the filter's clock must be on time \
                 (name another tick sensor with `tick = \"…\"`, or set its delay to 0)",
                log.sensors.get(tick_id).map_or("?", String::as_str),
                num(d)
            ),
        }),
        _ => Ok(()),
    }
}

/// Gives every measurement of `f` the plan's plausibility bound (`bound_<m>`).
fn install_bounds(f: &mut dyn DynFilter, plan: &Plan) {
    for (m, &bound) in f.measurements().iter().zip(&plan.bounds) {
        if let Some(slot) = f.param_mut(&format!("bound_{}", m.name)) {
            slot.iter_mut().for_each(|b| *b = bound);
        }
    }
}

/// [`run`], handing each tick's estimate to `sink` as it is computed instead of keeping
/// it (`RunResult::estimates` has the columns and no rows): memory does not grow with
/// the number of ticks.
pub fn run_into(
    f: &mut dyn DynFilter,
    log: &SensorLog,
    plan: &Plan,
    progress: &mut dyn FnMut(usize, usize),
    sink: Sink<'_>,
) -> Result<RunResult, RunError> {
    run_loop(f, log, plan, progress, sink, &mut Unobserved)
}

/// [`run_into`] with an observer.
fn run_loop(
    f: &mut dyn DynFilter,
    log: &SensorLog,
    plan: &Plan,
    progress: &mut dyn FnMut(usize, usize),
    sink: Sink<'_>,
    observer: &mut dyn Observer,
) -> Result<RunResult, RunError> {
    let tick_id = tick_sensor(log, plan.tick.as_deref())?;
    let routes = routes(&*f, log, &plan.feed)?;
    refuse_a_delayed_tick(log, &routes, tick_id, plan)?;
    install_bounds(f, plan);
    let aligned = match &plan.align {
        Some(a) => Some(
            a.apply(f, log)
                .map_err(|reason| RunError { at: None, reason })?,
        ),
        None => None,
    };
    let mut order: Vec<usize> = (0..log.samples.len()).collect();
    order.sort_by(|&a, &b| log.samples[a].t.total_cmp(&log.samples[b].t));
    let imu = ImuPlan::new(f, log, &order, &routes, plan);
    let var_states: Vec<usize> = variance_columns(&*f).iter().map(|v| v.state).collect();
    let result = RunResult {
        estimates: Table::new(estimate_columns_of(&*f)),
        aligned,
        rows: f
            .row_names()
            .iter()
            .map(|r| RowStats {
                name: (*r).to_owned(),
                ..RowStats::default()
            })
            .collect(),
        ..RunResult::default()
    };
    let gate_params: Vec<String> = f
        .measurements()
        .iter()
        .map(|m| format!("gate_{}", m.name))
        .collect();
    let n_rows = f.row_names().len();
    let mut l = Loop {
        u: vec![0.0; f.n_inputs()],
        row: Vec::with_capacity(f.state().len() + var_states.len()),
        f,
        plan,
        var_states,
        routes,
        tick_id,
        t_tick: None,
        t_filter: 0.0,
        line_filter: 0,
        emitted: false,
        tick: 0,
        ignored: vec![0; log.sensors.len()],
        result,
        watch: vec![GateWatch::default(); n_rows],
        gate_params,
        verdicts: Vec::new(),
        sink,
        counting: true,
        replaying: false,
        horizon: None,
        observer,
    };
    l.horizon = late::Horizon::for_plan(&*l.f, plan, n_rows);
    let fed = feed(&mut l, log, &order, &imu, progress);
    // The IMU variances back as they were, whether the run went through or not.
    imu.restore(&mut *l.f);
    fed?;
    l.count_averaging(&imu.sensors, log);
    if let (Some(tt), false) = (l.t_tick, l.emitted) {
        l.emit(tt)?;
    }
    progress(order.len(), order.len());
    let mut result = l.result;
    result.imu = imu.sensors;
    result.ticks = l.tick + u64::from(l.t_tick.is_some());
    result.ignored = log
        .sensors
        .iter()
        .zip(l.ignored)
        .filter(|(_, c)| *c > 0)
        .map(|(s, c)| (s.clone(), c))
        .collect();
    Ok(result)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::by_name;

    #[test]
    fn config_parses_and_applies_every_override() {
        let cfg = RunConfig::from_toml(
            r#"
            tick = "gyro"
            disable = ["gyro_z", "accel"]
            inhibit = ["b_g"]
            [params]
            r_mag = 2e-3
            m_ned = [1.0, 0.0, 0.0]
            [init]
            q = [0.0, 1.0, 0.0, 0.0]
            [init_var]
            b_g_1 = 0.5
            [gate]
            mag = 16.0
            [schedule]
            mag_x = { every = 3, phase = 1 }
            "#,
        )
        .expect("parses");
        let mut f = by_name("tracking").expect("tracking");
        let plan = cfg.apply(&mut *f).expect("applies");
        assert_eq!(f.param("r_mag"), Some(&[2e-3; 3][..]));
        assert_eq!(f.param("m_ned"), Some(&[1.0, 0.0, 0.0][..]));
        assert_eq!(f.param("gate_mag"), Some(&[16.0][..]));
        assert_eq!(&f.state()[9..13], &[0.0, 1.0, 0.0, 0.0]);
        assert_eq!(f.variance(17), 0.5);
        assert_eq!(f.variance(16), 1e-3);
        assert_eq!(plan.schedule[6], Every { every: 3, phase: 1 });
        assert_eq!(plan.schedule[7], Every { every: 1, phase: 0 });
        assert_eq!(f.update_row(2, 0.0, &[]), Err(Reject::Disabled));
        assert_eq!(f.update_row(4, 0.0, &[]), Err(Reject::Disabled));
    }

    #[test]
    fn config_errors_name_the_culprit() {
        let cases: &[(&str, &str)] = &[
            ("[params]\nnope = 1", "params.nope"),
            ("[params]\nm_ned = [1, 2]", "2 values given, 3 expected"),
            ("disable = [\"sonar\"]", "sonar"),
            ("inhibit = [\"zz\"]", "zz"),
            ("[gate]\nlidar = 3", "lidar"),
        ];
        for (text, want) in cases {
            let cfg = RunConfig::from_toml(text).expect("parses");
            let mut f = by_name("tracking").expect("tracking");
            let e = cfg.apply(&mut *f).expect_err(text).to_string();
            assert!(e.contains(want), "{text}: {e}");
        }
        assert!(RunConfig::from_toml("unknown_key = 1").is_err());
    }

    #[test]
    fn one_estimate_per_tick_and_statistics_count_every_sample() {
        let mut log = SensorLog::default();
        for k in 0..10 {
            let t = f64::from(k) * 0.04;
            log.push(t, "gyro", [0.0, 0.0, f64::NAN]);
            log.push(t, "accel", [0.0, 0.0, -9.81]);
            if k % 3 == 1 {
                log.push(t + 0.01, "mag", [0.454, 0.0, 0.891]);
            }
            log.push(t, "sonar", [1.0, 2.0, 3.0]);
        }
        let mut f = by_name("tracking").expect("tracking");
        let cfg = RunConfig::from_toml("[schedule]\naccel_x = { every = 2 }\n[gate]\nmag = 1e-12")
            .expect("config");
        let plan = cfg.apply(&mut *f).expect("applies");
        let r = run(&mut *f, &log, &plan, &mut |_, _| {}).expect("runs");
        assert_eq!(r.estimates.t.len(), 10);
        assert_eq!(r.ticks, 10);
        assert_eq!(r.estimates.columns.len(), 38);
        let by = |n: &str| r.rows.iter().find(|s| s.name == n).expect("row");
        assert_eq!(by("gyro_x").accepted, 10);
        assert_eq!(by("gyro_z").missing, 10);
        assert_eq!((by("accel_x").accepted, by("accel_x").not_due), (5, 5));
        assert_eq!(by("mag_x").accepted + by("mag_x").gated, 3);
        assert_eq!(r.ignored, vec![("sonar".to_owned(), 10)]);
        assert!(by("gyro_x").mean_nis().is_finite());
    }

    /// Each variance column of an estimate holds its state's variance: `var_q_1` the
    /// additive filter's P of `q_1`, `var_dtheta_q_0` the error-state twin's P of δθ_x (at
    /// `q_1`'s index), which has no `var_q_*` column (19 + 18 columns).
    #[test]
    fn the_variance_columns_hold_their_states_variances() {
        let cases = [
            ("tracking", "var_q_1", 10, 38),
            ("tracking_es", "var_dtheta_q_0", 10, 37),
        ];
        for (name, column, state, n_columns) in cases {
            let mut log = SensorLog::default();
            for k in 0..10 {
                let t = f64::from(k) * 0.04;
                log.push(t, "gyro", [0.01, 0.0, 0.0]);
                log.push(t, "accel", [0.0, 0.0, -9.81]);
            }
            let mut f = by_name(name).expect("built-in");
            let plan = RunConfig::from_toml("").expect("config");
            let plan = plan.apply(&mut *f).expect("applies");
            let r = run(&mut *f, &log, &plan, &mut |_, _| {}).expect("runs");
            let e = &r.estimates;
            assert_eq!(e.columns.len(), n_columns, "{name}");
            let c = e
                .column(column)
                .unwrap_or_else(|| panic!("{name}: no {column}"));
            let last = e.rows.last().expect("rows");
            assert_eq!(last[c], f.variance(state), "{name}: {column}");
            let q_variances = e.columns.iter().filter(|c| c.starts_with("var_q_")).count();
            assert_eq!(q_variances, if n_columns == 38 { 4 } else { 0 }, "{name}");
        }
    }

    /// A log of gyro ticks at `times` (lines 2, 3, …, as in a file).
    fn ticks(times: &[f64]) -> SensorLog {
        let mut log = SensorLog::default();
        for (k, &t) in times.iter().enumerate() {
            log.push(t, "gyro", [0.0; 3]);
            if let Some(s) = log.samples.last_mut() {
                s.line = k + 2;
            }
        }
        log
    }

    fn run_default(name: &str, log: &SensorLog) -> Result<RunResult, RunError> {
        let mut f = by_name(name).expect("filter");
        let plan = RunConfig::default().apply(&mut *f).expect("applies");
        run(&mut *f, log, &plan, &mut |_, _| {})
    }

    #[test]
    fn spans_are_bridged_in_a_bounded_number_of_steps() {
        assert_eq!(steps_for(0.04, DEFAULT_MAX_GAP), Some(1));
        assert_eq!(steps_for(1.9, DEFAULT_MAX_GAP), Some(19));
        assert_eq!(steps_for(MAX_GAP_LIMIT, MAX_GAP_LIMIT), Some(600));
        assert_eq!(steps_for(-1.0, DEFAULT_MAX_GAP), Some(0));
        for dt in [2.1, 1e9, 1e300, f64::INFINITY, f64::NAN] {
            assert_eq!(steps_for(dt, DEFAULT_MAX_GAP), None, "{dt}");
        }
        // Deterministic: a 1.9 s gap costs 1 + 19 predictions after the first tick.
        let r = run_default("tracking", &ticks(&[0.0, 0.04, 1.94])).expect("runs");
        assert_eq!((r.ticks, r.predictions), (3, 20));
    }

    #[test]
    fn a_gap_over_the_limit_stops_the_run_at_its_line() {
        for far in [2.5, 1000.0, 1e9, 1e300] {
            let e = run_default("tracking", &ticks(&[0.0, 0.04, far, far + 0.04]))
                .expect_err("refused");
            assert_eq!(e.at.map(|a| a.line), Some(4), "{e}");
            assert!(e.reason.contains("exceeds the limit of 2 s"), "{e}");
            assert!(e.reason.contains("line 3"), "{e}");
            let located = e.in_file(Path::new("log.csv")).to_string();
            assert!(located.starts_with("log.csv:4: a gap of"), "{located}");
        }
        // A longer limit in the config lets a 50 s gap through.
        let mut f = by_name("tracking").expect("filter");
        let plan = RunConfig::from_toml("max_gap = 60")
            .expect("parses")
            .apply(&mut *f)
            .expect("applies");
        let r = run(&mut *f, &ticks(&[0.0, 50.0]), &plan, &mut |_, _| {}).expect("runs");
        assert_eq!(r.predictions, 500);
        assert!(r.estimates.rows.iter().flatten().all(|v| v.is_finite()));
    }

    #[test]
    fn absurd_values_are_out_of_range_and_the_filter_keeps_running() {
        let mut log = ticks(&[0.0, 0.04, 0.08, 0.12]);
        log.push(0.05, "gyro", [1e308, 0.0, 0.0]);
        log.push(0.06, "accel", [0.0, -1e154, -9.81]);
        log.push(0.07, "mag", [f64::NAN, 1e300, 0.5]);
        let r = run_default("tracking", &log).expect("runs");
        let by = |n: &str| r.rows.iter().find(|s| s.name == n).expect("row");
        assert_eq!(by("gyro_x").out_of_range, 1);
        assert_eq!(by("accel_y").out_of_range, 1);
        assert_eq!((by("mag_x").missing, by("mag_y").out_of_range), (1, 1));
        assert_eq!(by("accel_z").accepted, 1, "{:?}", by("accel_z"));
        assert!(r.estimates.rows.iter().flatten().all(|v| v.is_finite()));
        // A config bound rejects what the default lets through (the gate off: a jump of
        // 0.1 rad/s from rest is beyond 5σ of the prior rate).
        let mut f = by_name("tracking").expect("filter");
        let plan = RunConfig::from_toml("[bound]\ngyro = 0.5\n[gate]\ngyro = inf")
            .expect("parses")
            .apply(&mut *f)
            .expect("applies");
        let mut log = ticks(&[0.0]);
        log.push(0.0, "gyro", [1.0, 0.1, 0.1]);
        let r = run(&mut *f, &log, &plan, &mut |_, _| {}).expect("runs");
        assert_eq!(r.rows[0].out_of_range, 1);
        assert_eq!(r.rows[1].accepted, 2);
    }

    /// The AHRS's heading-only `mag`: 3-axis samples of a body at yaw 30°, levelled with
    /// the estimate (the attitude input set to it), bring the yaw from 0° to 30° and leave
    /// it level; a vertical field has no heading (missing).
    #[test]
    fn a_compass_measurement_takes_the_levelled_heading_of_the_field() {
        let yaw = 30f64.to_radians();
        let dip = 63f64.to_radians();
        // C(q) m_ned for a yaw ψ: the field's horizontal part turned by −ψ in body axes.
        let m = [dip.cos() * yaw.cos(), -dip.cos() * yaw.sin(), dip.sin()];
        let mut log = SensorLog::default();
        for k in 0..500 {
            let t = f64::from(k) * 0.04;
            log.push(t, "gyro", [0.0; 3]);
            log.push(t, "accel", [0.0, 0.0, -9.81]);
            if k % 4 == 1 {
                log.push(t + 0.01, "mag", m);
            }
        }
        log.push(19.0, "mag", [0.0, 0.0, 1.0]);
        log.push(19.1, "mag", [1e154, 0.0, 0.0]);
        log.sort_by_time();
        let r = run_default("ahrs", &log).expect("runs");
        let by = |n: &str| r.rows.iter().find(|s| s.name == n).expect("row");
        assert_eq!(by("mag").out_of_range, 1, "an absurd field is out of range");
        assert_eq!((by("mag").accepted, by("mag").missing), (125, 1));
        let last = r.estimates.rows.last().expect("rows");
        let q = [last[0], last[1], last[2], last[3]];
        let [roll, pitch, psi, _] = crate::compare::attitude_error(q, [1.0, 0.0, 0.0, 0.0]);
        assert!((psi - 30.0).abs() < 0.5, "yaw {psi}°");
        assert!(roll.abs() < 1e-6 && pitch.abs() < 1e-6, "{roll}° {pitch}°");
    }

    /// `[align]`: at rest, rolled 10°, pitched −5° and turned 150° from north, noiseless.
    /// Started at the spec's identity, the tracking filter's magnetometer innovations are
    /// gated until the gate reopens after 5 s; it is still 85° off after 10 s (the bound:
    /// 45°). Aligned from the first 0.5 s (13 accelerometer and 3 magnetometer samples),
    /// it ends 5e-7° off: TRIAD on exact vectors is exact to rounding (the bound: 1e-3°).
    #[test]
    fn an_aligned_run_starts_from_the_attitude_the_first_samples_give() {
        use crate::math::{dcm, mat_vec, quat_exp, quat_mul, unit};
        let deg = std::f64::consts::PI / 180.0;
        let truth = quat_mul(
            quat_exp([0.0, 0.0, 150.0 * deg]),
            quat_mul(
                quat_exp([0.0, -5.0 * deg, 0.0]),
                quat_exp([10.0 * deg, 0.0, 0.0]),
            ),
        );
        let c = dcm(truth);
        let m_ned = unit([0.454, 0.0, 0.891]);
        let mut log = SensorLog::default();
        for k in 0..250 {
            let t = f64::from(k) * 0.04;
            log.push(t, "gyro", [0.0; 3]);
            log.push(t, "accel", mat_vec(&c, [0.0, 0.0, -9.81]));
            if k % 4 == 1 {
                log.push(t + 0.01, "mag", mat_vec(&c, m_ned));
            }
        }
        log.sort_by_time();
        let error_at_end = |config: &str| {
            let mut f = by_name("tracking").expect("tracking");
            let plan = RunConfig::from_toml(config).expect("parses").apply(&mut *f);
            let r = run(&mut *f, &log, &plan.expect("applies"), &mut |_, _| {}).expect("runs");
            let last = r.estimates.rows.last().expect("rows");
            let q0 = r.estimates.column("q_0").expect("q");
            let q = std::array::from_fn(|i| last[q0 + i]);
            (crate::compare::attitude_error(q, truth)[3], r.aligned)
        };
        let (unaligned, none) = error_at_end("[params]\nm_ned = [0.454, 0.0, 0.891]");
        assert!(unaligned > 45.0 && none.is_none(), "{unaligned}°");
        let (aligned, how) = error_at_end("[params]\nm_ned = [0.454, 0.0, 0.891]\n[align]");
        let how = how.expect("aligned");
        assert!(aligned < 1e-3, "{aligned}°");
        assert_eq!((how.accel_samples, how.mag_samples), (13, 3));
        assert!(how.to_string().contains("yaw 150.0°"), "{how}");
    }

    #[test]
    fn align_errors_name_the_key() {
        let cases: &[(&str, &str, &str)] = &[
            ("[align]\nseconds = 0", "align.seconds", "(0, 60] s"),
            (
                "[align]\nstate = \"w\"",
                "align.state",
                "no quaternion state `w`",
            ),
            (
                "[align]\nfield = \"g0\"",
                "align.field",
                "no 3-vector parameter `g0`",
            ),
            ("[align]\nsecond = 1", "", "unknown field `second`"),
        ];
        for (text, key, want) in cases {
            let mut f = by_name("tracking").expect("tracking");
            let e = match RunConfig::from_toml(text) {
                Ok(cfg) => cfg.apply(&mut *f).expect_err(text).to_string(),
                Err(e) => e.to_string(),
            };
            assert!(e.contains(key) && e.contains(want), "{text}: {e}");
        }
        let mut log = ticks(&[0.0, 0.04]);
        log.push(0.0, "mag", [0.4, 0.0, 0.9]);
        let mut f = by_name("tracking").expect("tracking");
        let plan = RunConfig::from_toml("[align]")
            .expect("parses")
            .apply(&mut *f);
        let e = run(&mut *f, &log, &plan.expect("applies"), &mut |_, _| {}).expect_err("no accel");
        assert!(e.reason.contains("no sensor `accel`"), "{e}");
    }

    /// `[feed]`: the localisation's delay rows take the log's `gps_pos`, which then feeds
    /// only them.
    #[test]
    fn a_measurement_is_fed_by_the_sensor_the_config_names() {
        let mut log = ticks(&[0.0, 0.04, 1.0]);
        log.push(1.0, "gps_pos", [1.0, 2.0, 3.0]);
        let mut f = by_name("localisation").expect("filter");
        let plan = RunConfig::from_toml("[feed]\ngps_pos_delayed = \"gps_pos\"")
            .expect("config")
            .apply(&mut *f)
            .expect("plan");
        let r = run(&mut *f, &log, &plan, &mut |_, _| {}).expect("runs");
        let by = |n: &str| r.rows.iter().find(|s| s.name == n).expect("row");
        assert_eq!(
            (by("gps_pos_delayed_x").accepted, by("gps_pos_x").accepted),
            (1, 0)
        );
    }

    #[test]
    fn estimates_stream_to_the_sink_and_a_sink_error_stops_the_run() {
        let log = ticks(&[0.0, 0.04, 0.08]);
        let mut f = by_name("tracking").expect("filter");
        let plan = Plan::defaults(&*f);
        let mut seen = Vec::new();
        let r = run_into(&mut *f, &log, &plan, &mut |_, _| {}, &mut |t, row| {
            seen.push((t, row.len()));
            Ok(())
        })
        .expect("runs");
        assert_eq!(seen, [(0.0, 38), (0.04, 38), (0.08, 38)]);
        assert!(r.estimates.rows.is_empty() && r.estimates.columns.len() == 38);
        let mut f = by_name("tracking").expect("filter");
        let e = run_into(&mut *f, &log, &plan, &mut |_, _| {}, &mut |_, _| {
            Err(std::io::Error::other("disk full"))
        })
        .expect_err("stops");
        assert!(e.reason.contains("cannot write the estimate") && e.reason.contains("disk full"));
    }

    #[test]
    fn a_missing_input_axis_keeps_the_previous_value() {
        let mut log = ticks(&[0.0, 0.04, 0.08]);
        log.push(0.01, "a_in", [0.0, 0.0, 0.0]);
        log.push(0.05, "a_in", [f64::NAN, 0.0, f64::NAN]);
        log.push(0.06, "accel", [0.0, 0.0, -9.81]);
        let r = run_default("orientation", &log).expect("runs");
        assert!(r.estimates.rows.iter().flatten().all(|v| v.is_finite()));
        assert_eq!(r.rows[3].accepted, 1, "{:?}", r.rows[3]);
    }

    #[test]
    fn a_broken_filter_stops_the_run_naming_the_line_and_the_culprit() {
        let mut f = by_name("tracking").expect("filter");
        assert_eq!(health(&*f), Ok(()));
        f.state_mut()[9] = f64::NAN;
        let e = health(&*f).expect_err("NaN");
        assert!(e.contains("`q_0` is NaN"), "{e}");
        let mut f = by_name("tracking").expect("filter");
        let mut diag: Vec<f64> = (0..19).map(|i| f.variance(i)).collect();
        diag[17] = -1e-3;
        f.set_diagonal_covariance(&diag);
        let e = health(&*f).expect_err("negative");
        assert!(e.contains("var_b_g_1") && e.contains("negative"), "{e}");
        // A finite but absurd initial rate overflows P at the first prediction: the run
        // stops at that tick's line instead of writing non-finite estimates.
        let mut f = by_name("tracking").expect("filter");
        let plan = RunConfig::from_toml("[init]\nw = 1e200")
            .expect("parses")
            .apply(&mut *f)
            .expect("applies");
        let e =
            run(&mut *f, &ticks(&[0.0, 0.04, 0.08]), &plan, &mut |_, _| {}).expect_err("broken");
        assert!(e.reason.contains("filter is broken"), "{e}");
        assert_eq!(e.at.map(|a| a.line), Some(3), "{e}");
    }
}
