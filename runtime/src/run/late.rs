//! Delayed measurements (issue 14): a measurement whose samples arrive `delay` seconds
//! after the time they measure (a GPS fix computed from signals 0.2 s old; `delay = …;`
//! in the spec or `[delay]` in the run config) is fused against the state of its own
//! time, and the estimate brought back to the present — a fusion horizon with
//! re-prediction:
//!
//! - before every IMU tick (at most one per `max_delay / 64` seconds) the loop keeps a
//!   snapshot of the filter (state, covariance, inputs, the gate watches, the clock), and
//!   it keeps every sample it fuses, in the order of their own times;
//! - a late sample of time `t − d` arriving at `t` restores the newest snapshot not later
//!   than `t − d` and fuses again, through the same loop, the samples kept after it, with
//!   the late one in its place: the result is exactly the filter that had received every
//!   sample at its own time (the same operations in the same order), at the cost of
//!   re-predicting `d` seconds of ticks per late sample (0.2 s at 25 Hz: 5 predictions and
//!   their IMU updates, twice a second for a 1 Hz GPS);
//! - the estimate rows already written stay as they were (what was known then); rows
//!   statistics count each sample once, when it first arrives.
//!
//! Both buffers are [`estimator_core::horizon::Ring`]s (fixed capacity, no allocation per
//! sample): [`SNAPSHOTS`] snapshots and [`EVENTS`] samples. When full they forget their
//! oldest entries; a late sample older than the oldest usable snapshot is not fused and
//! counted `late` (the run prints how many). At 25 Hz the samples kept span about a
//! minute; on a 1 kHz IMU that is not averaged, about two seconds.
//!
//! Why not PX4's output predictor (the filter runs on a delayed time horizon and a
//! complementary filter predicts its state to the present): it needs every sensor
//! buffered to the longest delay and a second, hand-tuned estimator; re-prediction is
//! exact, generic over any spec, and costs little at the period of a spec filter.

use estimator_core::horizon::Ring;

use super::{Loop, Plan, RunError, Sample};
use crate::filter::DynFilter;
use crate::lockout::GateWatch;

/// Snapshots kept.
pub const SNAPSHOTS: usize = 256;

/// Samples kept.
pub const EVENTS: usize = 4096;

/// The loop as it was before a tick.
#[derive(Clone, Debug, Default)]
pub(super) struct Snapshot {
    /// Samples fused before it.
    seq: u64,
    /// The time of the tick it precedes.
    t: f64,
    t_filter: f64,
    line_filter: usize,
    t_tick: Option<f64>,
    tick: u64,
    x: Vec<f64>,
    p: Vec<f64>,
    u: Vec<f64>,
    watch: Vec<GateWatch>,
}

/// A sample fused, at its own time; `fresh`: to be counted (the late one, fused again).
#[derive(Clone, Copy, Debug)]
pub(super) struct Event {
    sample: Sample,
    fresh: bool,
}

/// The snapshots and samples of the recent past.
pub(super) struct Horizon {
    snaps: Ring<Snapshot, SNAPSHOTS>,
    events: Ring<Event, EVENTS>,
    /// Samples fused so far (the next one's sequence number).
    pushed: u64,
    /// The samples to fuse again (reused; capacity `EVENTS + 1`).
    scratch: Vec<Event>,
    /// The shortest time between snapshots.
    spacing: f64,
}

impl Horizon {
    /// A horizon for `f` when the plan delays a measurement, else `None`.
    pub(super) fn for_plan(f: &dyn DynFilter, plan: &Plan, n_rows: usize) -> Option<Box<Self>> {
        let longest = plan.delays.iter().copied().fold(0.0, f64::max);
        if longest.is_nan() || longest <= 0.0 {
            return None;
        }
        let fill = Snapshot {
            x: vec![0.0; f.state().len()],
            p: vec![0.0; f.covariance().len()],
            u: vec![0.0; f.n_inputs()],
            watch: vec![GateWatch::default(); n_rows],
            ..Snapshot::default()
        };
        let none = Event {
            sample: Sample {
                t: 0.0,
                sensor: 0,
                v: [0.0; 3],
                line: 0,
            },
            fresh: false,
        };
        Some(Box::new(Horizon {
            snaps: Ring::new(fill),
            events: Ring::new(none),
            pushed: 0,
            scratch: Vec::with_capacity(EVENTS + 1),
            spacing: longest / (SNAPSHOTS / 4) as f64,
        }))
    }

    /// The sequence number of the oldest sample kept.
    fn first_seq(&self) -> u64 {
        self.pushed - self.events.len() as u64
    }
}

impl Loop<'_> {
    /// Keeps the loop's state before the tick at `t` (unless the last snapshot is
    /// closer than the spacing).
    pub(super) fn snapshot(&mut self, t: f64) {
        let Some(h) = self.horizon.as_deref_mut() else {
            return;
        };
        if h.snaps.newest().is_some_and(|s| t - s.t < h.spacing) {
            return;
        }
        let seq = h.pushed;
        let Some(s) = h.snaps.push() else {
            return;
        };
        (s.seq, s.t, s.t_filter, s.line_filter) = (seq, t, self.t_filter, self.line_filter);
        (s.t_tick, s.tick) = (self.t_tick, self.tick);
        copy(&mut s.x, self.f.state());
        copy(&mut s.p, self.f.covariance());
        copy(&mut s.u, &self.u);
        copy(&mut s.watch, &self.watch);
    }

    /// Keeps sample `s` (just fused) for a later re-fusion; forgets the snapshots whose
    /// samples are no longer all kept.
    pub(super) fn record(&mut self, s: &Sample) {
        let Some(h) = self.horizon.as_deref_mut() else {
            return;
        };
        if h.events.push_value(Event {
            sample: *s,
            fresh: false,
        }) {
            h.pushed += 1;
        }
        let first = h.first_seq();
        let stale = h.snaps.iter().take_while(|s| s.seq < first).count();
        h.snaps.drop_oldest(stale);
    }

    /// Sample `s` of a measurement `delay` seconds late: fused at its own time, the
    /// samples after that time fused again (see the module documentation).
    pub(super) fn late(&mut self, s: &Sample, delay: f64) -> Result<(), RunError> {
        self.emit_due(s.t)?;
        let own = Sample {
            t: s.t - delay,
            ..*s
        };
        let Some(h) = self.horizon.as_deref() else {
            return self.sample(&own);
        };
        if h.events.newest().is_none_or(|e| e.sample.t <= own.t) {
            // Nothing was fused after its time: it comes in order.
            self.result.late_fused += 1;
            return self.sample(&own);
        }
        let first = h.first_seq();
        let Some(i) = h
            .snaps
            .rposition(|sn| sn.t_filter <= own.t && sn.seq >= first)
        else {
            self.count_late(s);
            return Ok(());
        };
        let Some(start) = self.restore(i) else {
            return Ok(());
        };
        let again = self.after(start, own);
        let result = self.fuse_again(&again);
        self.result.late_fused += 1;
        self.result.replayed += again.len().saturating_sub(1) as u64;
        if let Some(h) = self.horizon.as_deref_mut() {
            h.scratch = again;
        }
        result
    }

    /// Puts the loop back to snapshot `i` (forgotten with the later ones: they are taken
    /// again); the index of the first sample kept after it.
    fn restore(&mut self, i: usize) -> Option<usize> {
        let h = self.horizon.as_deref_mut()?;
        let first = h.first_seq();
        let sn = h.snaps.get(i)?;
        overwrite(self.f.state_mut(), &sn.x);
        overwrite(self.f.covariance_mut(), &sn.p);
        overwrite(&mut self.u, &sn.u);
        overwrite(&mut self.watch, &sn.watch);
        (self.t_filter, self.line_filter) = (sn.t_filter, sn.line_filter);
        (self.t_tick, self.tick) = (sn.t_tick, sn.tick);
        let seq = sn.seq;
        h.pushed = seq;
        h.snaps.truncate(i);
        usize::try_from(seq - first).ok()
    }

    /// The samples kept from index `start` on (then forgotten: they are kept again as
    /// they are fused again), with `own` in its place among them.
    fn after(&mut self, start: usize, own: Sample) -> Vec<Event> {
        let Some(h) = self.horizon.as_deref_mut() else {
            return Vec::new();
        };
        let mut again = std::mem::take(&mut h.scratch);
        again.clear();
        let own = Event {
            sample: own,
            fresh: true,
        };
        let mut placed = false;
        for e in h.events.iter().skip(start) {
            if !placed && e.sample.t > own.sample.t {
                again.push(own);
                placed = true;
            }
            again.push(Event { fresh: false, ..*e });
        }
        if !placed {
            again.push(own);
        }
        h.events.truncate(start);
        again
    }

    /// Fuses `events` again through the loop, writing no estimate row, counting only the
    /// fresh one; the current tick's row is written (or not yet) as before.
    fn fuse_again(&mut self, events: &[Event]) -> Result<(), RunError> {
        let emitted = self.emitted;
        self.replaying = true;
        let mut result = Ok(());
        for e in events {
            self.counting = e.fresh;
            result = self.sample(&e.sample);
            if result.is_err() {
                break;
            }
        }
        (self.counting, self.replaying, self.emitted) = (true, false, emitted);
        result
    }

    /// Counts a sample older than the horizon against its rows.
    fn count_late(&mut self, s: &Sample) {
        if let Some(super::Route::Rows { first, len, .. }) = self.routes.get(s.sensor).copied() {
            for st in self.result.rows.iter_mut().skip(first).take(len) {
                st.late += 1;
            }
        }
    }
}

/// Copies `from` into `to` (same lengths after the first call: no allocation).
fn copy<T: Copy>(to: &mut Vec<T>, from: &[T]) {
    to.clear();
    to.extend_from_slice(from);
}

/// Copies `from` over `to`, element by element (equal lengths).
fn overwrite<T: Copy>(to: &mut [T], from: &[T]) {
    to.iter_mut().zip(from).for_each(|(t, f)| *t = *f);
}

#[cfg(test)]
mod tests {
    use crate::filter::by_name;
    use crate::log::SensorLog;
    use crate::run::{run, RunConfig, RunResult};

    /// 4 s of a body turning about z at 0.3 rad/s, gyro and accelerometer at 25 Hz, a
    /// position and a velocity at `fix + k` s (k = 1, 2, 3) arriving `late` seconds after.
    fn log(late: f64) -> SensorLog {
        let mut log = SensorLog::default();
        for k in 0..=100 {
            let t = f64::from(k) * 0.04;
            log.push(t, "gyro", [0.0, 0.0, 0.3]);
            log.push(t, "accel", [0.0, 0.0, -9.81]);
        }
        for k in 1..=3 {
            let t = f64::from(k) - 0.2;
            log.push(t + late, "gps_pos", [0.5 * f64::from(k), -1.0, 0.2]);
            log.push(t + late, "gps_vel", [0.5, 0.0, 0.0]);
        }
        log.sort_by_time();
        for (i, s) in log.samples.iter_mut().enumerate() {
            s.line = i + 2;
        }
        log
    }

    fn run_with(log: &SensorLog, config: &str) -> RunResult {
        let mut f = by_name("tracking").expect("tracking");
        let plan = RunConfig::from_toml(config)
            .expect("config")
            .apply(&mut *f)
            .expect("plan");
        run(&mut *f, log, &plan, &mut |_, _| {}).expect("runs")
    }

    #[test]
    fn a_late_sample_fused_at_its_time_gives_the_filter_that_had_it_on_time() {
        let on_time = run_with(&log(0.0), "");
        let late = run_with(&log(0.2), "[delay]\ngps_pos = 0.2\ngps_vel = 0.2");
        // Every row after the last fix arrived (3 s): the same bits.
        let from = on_time
            .estimates
            .t
            .iter()
            .position(|&t| t >= 3.0)
            .expect("3 s");
        assert_eq!(late.estimates.t, on_time.estimates.t);
        for (a, b) in late.estimates.rows[from..]
            .iter()
            .zip(&on_time.estimates.rows[from..])
        {
            assert_eq!(a, b);
        }
        // Before it, the rows are what was known then: the late run lags.
        assert_ne!(
            late.estimates.rows[from - 3],
            on_time.estimates.rows[from - 3]
        );
        for (a, b) in late.rows.iter().zip(&on_time.rows) {
            assert_eq!(
                (a.accepted, a.gated, a.late),
                (b.accepted, b.gated, 0),
                "{}",
                a.name
            );
        }
        assert_eq!(late.late_fused, 6);
        // Each fix re-fuses the 0.2 s (5 ticks of gyro and accelerometer) after it.
        assert!(late.replayed >= 6 * 10, "{}", late.replayed);
        assert_eq!((on_time.late_fused, on_time.replayed), (0, 0));
    }

    #[test]
    fn a_sample_older_than_the_horizon_is_counted_late_not_fused() {
        // A fix of −0.15 s, before the first tick: no snapshot holds its time.
        let mut l = log(0.2);
        l.push(0.05, "gps_pos", [9.0, 9.0, 9.0]);
        l.sort_by_time();
        let r = run_with(&l, "[delay]\ngps_pos = 0.2\ngps_vel = 0.2");
        let row = r.rows.iter().find(|s| s.name == "gps_pos_x").expect("row");
        assert_eq!((row.accepted, row.late), (3, 1), "{row:?}");
        assert!(
            r.to_string().contains("late: 1 samples of `gps_pos_x`"),
            "{r}"
        );
    }

    #[test]
    fn the_spec_delay_is_the_default_and_the_tick_cannot_be_late() {
        // `delay = 0.2;` in the spec (run by the interpreter, the compiled filter's bits)
        // is the config's `[delay]`.
        let source = crate::filter::builtin_source("tracking").expect("tracking");
        let source = source.replace("variance = 4.0;", "variance = 4.0;\n    delay = 0.2;");
        let source = source.replace("variance = 0.04;", "variance = 0.04;\n    delay = 0.2;");
        let spec = estimator_spec::parse_str("late.est", &source).expect("checks");
        let info = crate::spec::SpecInfo::of(&spec);
        let mut f = crate::filter::interpreted(&spec);
        let plan = RunConfig::default()
            .apply_with(&mut *f, &info)
            .expect("plan");
        assert_eq!(plan.delays, [0.0, 0.0, 0.0, 0.2, 0.2]);
        let from_spec = run(&mut *f, &log(0.2), &plan, &mut |_, _| {}).expect("runs");
        let from_config = run_with(&log(0.2), "[delay]\ngps_pos = 0.2\ngps_vel = 0.2");
        assert_eq!(from_spec.estimates.rows, from_config.estimates.rows);
        // The config overrides the spec: 0 fuses at arrival.
        let mut f = crate::filter::interpreted(&spec);
        let plan = RunConfig::from_toml("[delay]\ngps_pos = 0\ngps_vel = 0")
            .expect("config")
            .apply_with(&mut *f, &info)
            .expect("plan");
        let now = run(&mut *f, &log(0.2), &plan, &mut |_, _| {}).expect("runs");
        assert_eq!(now.estimates.rows, run_with(&log(0.2), "").estimates.rows);
        let mut f = by_name("tracking").expect("tracking");
        let plan = RunConfig::from_toml("imu = \"per_sample\"\n[delay]\ngyro = 0.1")
            .expect("config")
            .apply(&mut *f)
            .expect("plan");
        let e = run(&mut *f, &log(0.0), &plan, &mut |_, _| {}).expect_err("refused");
        assert!(
            e.reason.contains("the tick sensor `gyro` is delayed"),
            "{e}"
        );
    }
}
