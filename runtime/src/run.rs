//! The run loop of the report's Figure 6, generic over every generated filter: predict at
//! each IMU tick, fuse each measurement row as its sample arrives (in time order), under
//! the row mask, the fusion schedule, state inhibition and the innovation gate; keep
//! per-row statistics (accepted, rejected by reason, mean normalised innovation squared).
//!
//! [`RunConfig`] is the TOML file of `estc run --config`:
//!
//! ```toml
//! tick = "gyro"                    # the sensor whose samples are the IMU ticks
//! timing = "at_arrival"            # or "at_last_tick": see [`Timing`]
//! disable = ["gyro_z", "accel_z"]  # rows or whole measurements not fused
//! inhibit = ["b_g"]                # state blocks or elements frozen (gain forced to 0)
//! [params]                         # any Params field: spec parameters, q_<block>
//! m_ned = [0.454, 0.0, 0.891]      # (noise density), r_<measurement> (variance),
//! r_mag = 2e-3                     # gate_<measurement>; a single number fills a block
//! [init]                           # initial state, by block or element
//! q = [1, 0, 0, 0]
//! [init_var]                       # initial variances (diagonal of P0)
//! b_g = 1e-3
//! [gate]                           # innovation gates γ (ν² > γ·s rejects), by measurement
//! mag = 16.0
//! [schedule]                       # decimation: fused when (tick + phase) % every == 0
//! accel_x = { every = 3, phase = 0 }
//! ```

use std::collections::BTreeMap;
use std::fmt;

use serde::Deserialize;

use crate::filter::{select_rows, select_states, DynFilter, Innovation, Reject};
use crate::log::{estimate_columns, SensorLog, Table};

/// One number (filling the whole field) or one per element.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum Values {
    One(f64),
    Many(Vec<f64>),
}

impl Values {
    fn fill(&self, out: &mut [f64], what: &str) -> Result<(), String> {
        match self {
            Values::One(v) => out.iter_mut().for_each(|o| *o = *v),
            Values::Many(v) if v.len() == out.len() => out.copy_from_slice(v),
            Values::Many(v) => {
                return Err(format!(
                    "{what}: {} values given, {} expected",
                    v.len(),
                    out.len()
                ))
            }
        }
        Ok(())
    }
}

/// A row's decimation.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub struct Every {
    pub every: u32,
    #[serde(default)]
    pub phase: u32,
}

/// The overrides of a run (see the module docs for the TOML form).
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    #[serde(default)]
    pub tick: Option<String>,
    #[serde(default)]
    pub timing: Timing,
    #[serde(default)]
    pub params: BTreeMap<String, Values>,
    #[serde(default)]
    pub init: BTreeMap<String, Values>,
    #[serde(default)]
    pub init_var: BTreeMap<String, Values>,
    #[serde(default)]
    pub disable: Vec<String>,
    #[serde(default)]
    pub inhibit: Vec<String>,
    #[serde(default)]
    pub gate: BTreeMap<String, f64>,
    #[serde(default)]
    pub schedule: BTreeMap<String, Every>,
}

impl RunConfig {
    /// Parses the TOML text of a config.
    pub fn from_toml(text: &str) -> Result<Self, String> {
        toml::from_str(text).map_err(|e| e.to_string())
    }

    /// Applies the overrides to `f` and returns the schedule (every, phase) per row.
    pub fn apply(&self, f: &mut dyn DynFilter) -> Result<Vec<Every>, String> {
        let name = f.name().to_owned();
        let known = f.param_fields().join(", ");
        for (field, v) in &self.params {
            let slot = f.param_mut(field).ok_or_else(|| {
                format!("params.{field}: `{name}` has no such parameter (known: {known})")
            })?;
            v.fill(slot, &format!("params.{field}"))?;
        }
        for (m, gamma) in &self.gate {
            let slot = f
                .param_mut(&format!("gate_{m}"))
                .ok_or_else(|| format!("gate.{m}: `{name}` has no measurement `{m}`"))?;
            slot.iter_mut().for_each(|s| *s = *gamma);
        }
        for (sel, v) in &self.init {
            let idx = states(f, sel, "init")?;
            let mut vals = vec![0.0; idx.len()];
            v.fill(&mut vals, &format!("init.{sel}"))?;
            for (i, val) in idx.into_iter().zip(vals) {
                if let Some(x) = f.state_mut().get_mut(i) {
                    *x = val;
                }
            }
        }
        if !self.init_var.is_empty() {
            let mut diag: Vec<f64> = (0..f.state_names().len()).map(|i| f.variance(i)).collect();
            for (sel, v) in &self.init_var {
                let idx = states(f, sel, "init_var")?;
                let mut vals = vec![0.0; idx.len()];
                v.fill(&mut vals, &format!("init_var.{sel}"))?;
                for (i, val) in idx.into_iter().zip(vals) {
                    if let Some(d) = diag.get_mut(i) {
                        *d = val;
                    }
                }
            }
            f.set_diagonal_covariance(&diag);
        }
        for sel in &self.disable {
            for r in rows(f, sel, "disable")? {
                f.set_row_enabled(r, false);
            }
        }
        for sel in &self.inhibit {
            for i in states(f, sel, "inhibit")? {
                f.set_inhibited(i, true);
            }
        }
        let mut schedule = vec![Every { every: 1, phase: 0 }; f.row_names().len()];
        for (sel, e) in &self.schedule {
            for r in rows(f, sel, "schedule")? {
                if let Some(s) = schedule.get_mut(r) {
                    *s = *e;
                }
            }
        }
        Ok(schedule)
    }
}

fn states(f: &dyn DynFilter, sel: &str, what: &str) -> Result<Vec<usize>, String> {
    select_states(f, sel).ok_or_else(|| {
        format!(
            "{what}: `{}` has no state block or element `{sel}`",
            f.name()
        )
    })
}

fn rows(f: &dyn DynFilter, sel: &str, what: &str) -> Result<Vec<usize>, String> {
    select_rows(f, sel)
        .ok_or_else(|| format!("{what}: `{}` has no measurement or row `{sel}`", f.name()))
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
    pub non_finite: u64,
    pub non_positive_variance: u64,
    pub gated: u64,
    pub disabled: u64,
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
            Err(Reject::NonPositiveVariance) => self.non_positive_variance += 1,
        }
    }
}

/// The outcome of a run.
#[derive(Clone, Debug, Default)]
pub struct RunResult {
    /// One row per IMU tick: the state then the diagonal of P.
    pub estimates: Table,
    pub rows: Vec<RowStats>,
    /// Sensors of the log that the filter has no measurement or input for, with counts.
    pub ignored: Vec<(String, u64)>,
    pub ticks: u64,
}

impl fmt::Display for RunResult {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{:<14}{:>9}{:>9}{:>8}{:>8}{:>9}{:>8}{:>10}",
            "row", "accepted", "gated", "other", "missing", "disabled", "not due", "mean NIS"
        )?;
        for r in &self.rows {
            writeln!(
                f,
                "{:<14}{:>9}{:>9}{:>8}{:>8}{:>9}{:>8}{:>10.3}",
                r.name,
                r.accepted,
                r.gated,
                r.non_finite + r.non_positive_variance,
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
        Ok(())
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

/// Predicts over `dt` in equal steps of at most [`MAX_STEP`].
fn advance(f: &mut dyn DynFilter, dt: f64, u: &[f64]) {
    if dt <= 0.0 {
        return;
    }
    let steps = (dt / MAX_STEP).ceil().max(1.0);
    for _ in 0..steps as u64 {
        f.predict(dt / steps, u);
    }
}

/// Runs `f` over `log` (any order: samples are taken by time, file order kept for equal
/// times) with the fusion `schedule` of [`RunConfig::apply`]. `tick` names the IMU sensor
/// (default `gyro`, else `accel`). `progress(done, total)` is called now and then.
pub fn run(
    f: &mut dyn DynFilter,
    log: &SensorLog,
    schedule: &[Every],
    tick: Option<&str>,
    timing: Timing,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<RunResult, String> {
    let tick_name = match tick {
        Some(t) => t,
        None if log.sensors.iter().any(|s| s == "gyro") => "gyro",
        None => "accel",
    };
    let tick_id = log
        .sensors
        .iter()
        .position(|s| s == tick_name)
        .ok_or_else(|| format!("the log has no `{tick_name}` samples to tick the filter"))?;
    let meas = f.measurements();
    let inputs = f.inputs();
    let routes: Vec<Route> = log
        .sensors
        .iter()
        .map(|s| {
            if let Some(k) = meas.iter().position(|m| m.name == *s) {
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
            }
        })
        .collect();
    for (s, r) in log.sensors.iter().zip(&routes) {
        if let Route::Rows { len, .. } | Route::Input { len, .. } = r {
            if *len > 3 {
                return Err(format!("`{s}` has {len} elements; a log row carries 3"));
            }
        }
    }
    let mut order: Vec<usize> = (0..log.samples.len()).collect();
    order.sort_by(|&a, &b| log.samples[a].t.total_cmp(&log.samples[b].t));

    let names = f.state_names();
    let n = names.len();
    let columns = estimate_columns(&names);
    let mut result = RunResult {
        estimates: Table::new(columns),
        rows: f
            .row_names()
            .iter()
            .map(|r| RowStats {
                name: (*r).to_owned(),
                ..RowStats::default()
            })
            .collect(),
        ignored: Vec::new(),
        ticks: 0,
    };
    let mut ignored = vec![0u64; log.sensors.len()];
    let mut u = vec![0.0; f.n_inputs()];
    // The last tick's time, and the filter's time (later when predicted to a sample).
    let mut t_tick: Option<f64> = None;
    let mut t_filter = 0.0;
    let mut emitted = false;
    let mut tick: u64 = 0;
    let emit = |f: &dyn DynFilter, t: f64, table: &mut Table| {
        let mut row = Vec::with_capacity(2 * n);
        row.extend_from_slice(f.state());
        row.extend((0..n).map(|i| f.variance(i)));
        table.t.push(t);
        table.rows.push(row);
    };
    let total = order.len();
    for (k, &si) in order.iter().enumerate() {
        if k % 4096 == 0 {
            progress(k, total);
        }
        let s = &log.samples[si];
        if let Some(tt) = t_tick {
            if s.t > tt && !emitted {
                emit(&*f, tt, &mut result.estimates);
                emitted = true;
            }
        }
        let route = routes.get(s.sensor).copied().unwrap_or(Route::Ignored);
        if s.sensor == tick_id {
            match t_tick {
                None => {
                    t_tick = Some(s.t);
                    t_filter = s.t;
                }
                Some(tt) if s.t > tt => {
                    advance(&mut *f, s.t - t_filter, &u);
                    t_filter = s.t;
                    t_tick = Some(s.t);
                    tick += 1;
                    emitted = false;
                }
                Some(_) => {}
            }
        } else if matches!(route, Route::Rows { .. }) && t_tick.is_some() && s.t > t_filter {
            if let Timing::AtArrival = timing {
                advance(&mut *f, s.t - t_filter, &u);
                t_filter = s.t;
            }
        }
        match route {
            Route::Ignored => {
                if let Some(c) = ignored.get_mut(s.sensor) {
                    *c += 1;
                }
            }
            Route::Input { offset, len } => {
                for (j, v) in s.v.iter().take(len).enumerate() {
                    if let Some(slot) = u.get_mut(offset + j) {
                        *slot = *v;
                    }
                }
            }
            Route::Rows {
                meas: k,
                first,
                len,
            } => {
                // Every row due and present: the vector update (the rows in order, P
                // corrected once); otherwise row by row.
                let due = |row: usize| {
                    schedule.get(row).is_none_or(|e| {
                        (tick + u64::from(e.phase)).checked_rem(u64::from(e.every)) == Some(0)
                    })
                };
                let ys = &s.v[..len.min(s.v.len())];
                let all_due = ys.len() == len
                    && len > 1
                    && ys.iter().all(|y| !y.is_nan())
                    && (first..first + len).all(due);
                let mut out = [Err(Reject::Disabled); 3];
                if all_due && f.update_measurement(k, ys, &u, &mut out[..len]) {
                    for (j, r) in out[..len].iter().enumerate() {
                        if let Some(st) = result.rows.get_mut(first + j) {
                            st.count(*r);
                        }
                    }
                    continue;
                }
                for (j, &y) in s.v.iter().take(len).enumerate() {
                    let row = first + j;
                    let Some(st) = result.rows.get_mut(row) else {
                        continue;
                    };
                    if !due(row) {
                        st.not_due += 1;
                        continue;
                    }
                    if y.is_nan() {
                        st.missing += 1;
                        continue;
                    }
                    st.count(f.update_row(row, y, &u));
                }
            }
        }
    }
    if let (Some(tt), false) = (t_tick, emitted) {
        emit(&*f, tt, &mut result.estimates);
    }
    progress(total, total);
    result.ticks = tick + u64::from(t_tick.is_some());
    result.ignored = log
        .sensors
        .iter()
        .zip(ignored)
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
        let schedule = cfg.apply(&mut *f).expect("applies");
        assert_eq!(f.param("r_mag"), Some(&[2e-3; 3][..]));
        assert_eq!(f.param("m_ned"), Some(&[1.0, 0.0, 0.0][..]));
        assert_eq!(f.param("gate_mag"), Some(&[16.0][..]));
        assert_eq!(&f.state()[9..13], &[0.0, 1.0, 0.0, 0.0]);
        assert_eq!(f.variance(17), 0.5);
        assert_eq!(f.variance(16), 1e-3);
        assert_eq!(schedule[6], Every { every: 3, phase: 1 });
        assert_eq!(schedule[7], Every { every: 1, phase: 0 });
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
            let e = cfg.apply(&mut *f).expect_err(text);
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
        let schedule = cfg.apply(&mut *f).expect("applies");
        let r = run(
            &mut *f,
            &log,
            &schedule,
            None,
            Timing::AtArrival,
            &mut |_, _| {},
        )
        .expect("runs");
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
}
