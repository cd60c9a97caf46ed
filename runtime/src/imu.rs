//! IMU rates (issue 14): a filter tuned at its spec's `period` (25 Hz for the shipped
//! specs) behaves the same on a 100 Hz–1 kHz IMU. The shipped specs' measurement
//! variances are per sample of a 25 Hz IMU; fused N times faster with the same variance,
//! a gyro or accelerometer is trusted N times too much (issue 14: at 250 Hz one
//! accelerometer jolt pulled the yaw by 24°). Two mechanisms, for the run loop's IMU
//! sensors (`gyro` and `accel`, or `imu_sensors`):
//!
//! - **`scale`** (the default): predict and fuse at every IMU sample, each IMU row's
//!   variance the spec's times `period / Δt` (Δt the sensor's median sample interval;
//!   no change for a sensor at or below the spec's rate). The spec's variance is then
//!   what it was tuned as — the variance of one sample per period, `r·period` a noise
//!   density — and N samples of variance `N·r` carry the information of one sample of
//!   variance `r`: the same tuning, while the attitude is integrated N times finer. A
//!   sensor sampled N times faster (its bandwidth widened in proportion) has N times the
//!   variance per sample: the simulator's IMU keeps its noise density at any rate.
//! - **`average`**: replace the IMU samples by their means over spans of about the
//!   period, each stamped at the mean time of its samples, and predict at the period:
//!   one prediction and one update per period, a running sum per axis — what a small
//!   microcontroller affords. The mean of N samples has the 25 Hz sample's variance
//!   again; the mean of a signal linear in time is its value at the mean time, so the
//!   filter's timing is kept (the estimate of a period is known half a period after its
//!   time stamp). It gives up the finer integration: on the real bench log's hand-turned
//!   motion (rates to 200°/s reversing within 0.1 s) a 40 ms Euler step lags.
//!
//! `per_sample` (config `imu = "per_sample"`) fuses every sample with the spec's variance
//! as it is, the behaviour before issue 14.
//!
//! Averaging's grouping, per sensor, in time order: a sample closes its group when the
//! group then spans at least `period` less half the last sample interval since the
//! previous group closed (a 248 Hz IMU gives groups of 10, a 60 Hz one groups of 2, a
//! 25 Hz log groups of one: samples unchanged, bit for bit); a sample after a gap longer
//! than the period starts a new group. Per axis the mean is over the finite values within
//! the measurement's plausibility bound (those beyond it counted `range` for that row);
//! an axis with none is missing (`NaN`).

use crate::log::Sample;

/// The open group of one sensor.
#[derive(Clone, Copy, Debug, Default)]
struct Group {
    n: u32,
    t_sum: f64,
    sum: [Option<f64>; 3],
    count: [u32; 3],
    /// The last member's file index and line, and time.
    index: usize,
    line: usize,
    t_last: f64,
}

/// An averaged sample and the file index that orders it among samples of equal time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Averaged {
    pub sample: Sample,
    pub index: usize,
}

/// What averaging did to one sensor's samples: members seen, averages written, and per
/// axis the values left out as non-finite or beyond the bound.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SensorAverage {
    pub samples: u64,
    pub averages: u64,
    pub missing: [u64; 3],
    pub out_of_range: [u64; 3],
}

/// Groups one sensor's samples (given in time order with their file indices) into
/// averages over about `period` seconds, each value `|v| ≤ bound` counted.
pub struct Averager {
    period: f64,
    bound: f64,
    open: Option<Group>,
    /// When the previous group closed (its last sample's time).
    closed_at: Option<f64>,
    /// The previous sample's time.
    t_prev: Option<f64>,
    pub stats: SensorAverage,
}

impl Averager {
    pub fn new(period: f64, bound: f64) -> Self {
        Averager {
            period,
            bound,
            open: None,
            closed_at: None,
            t_prev: None,
            stats: SensorAverage::default(),
        }
    }

    /// Adds sample `s` (file index `index`); the averages it completes go to `out`.
    pub fn push(&mut self, s: &Sample, index: usize, out: &mut Vec<Averaged>) {
        self.stats.samples += 1;
        if let Some(g) = &self.open {
            if s.t - g.t_last > self.period {
                self.flush(s.sensor, out);
            }
        }
        let dt = self.t_prev.map_or(f64::INFINITY, |t| s.t - t);
        self.t_prev = Some(s.t);
        let mut g = self.open.take().unwrap_or_default();
        g.n += 1;
        g.t_sum = if g.n == 1 { s.t } else { g.t_sum + s.t };
        for (k, &v) in s.v.iter().enumerate() {
            if v.is_nan() {
                self.stats.missing[k] += 1;
            } else if v.abs() > self.bound {
                self.stats.out_of_range[k] += 1;
            } else {
                g.sum[k] = Some(g.sum[k].map_or(v, |acc| acc + v));
                g.count[k] += 1;
            }
        }
        (g.index, g.line, g.t_last) = (index, s.line, s.t);
        self.open = Some(g);
        let closes = match self.closed_at {
            None => true,
            Some(c) => s.t - c >= self.period - dt.min(self.period) / 2.0,
        };
        if closes {
            self.flush(s.sensor, out);
        }
    }

    /// Writes the open group's average, if any (at the end of the log, or before a gap).
    pub fn flush(&mut self, sensor: usize, out: &mut Vec<Averaged>) {
        let Some(g) = self.open.take() else {
            return;
        };
        let v: [f64; 3] = std::array::from_fn(|k| match g.sum[k] {
            Some(sum) => sum / f64::from(g.count[k]),
            None => f64::NAN,
        });
        out.push(Averaged {
            sample: Sample {
                t: g.t_sum / f64::from(g.n),
                sensor,
                v,
                line: g.line,
            },
            index: g.index,
        });
        self.stats.averages += 1;
        self.closed_at = Some(g.t_last);
    }
}

/// How the run loop treats a fast IMU (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ImuMode {
    /// Every sample fused, its variance scaled by `period / Δt`.
    Scale,
    /// The samples averaged over the period.
    Average,
    /// Every sample fused with the spec's variance.
    PerSample,
}

/// The median interval between consecutive samples of `sensor` among `samples`, visited
/// in `order` (time order) [s]; `None` with fewer than two samples.
pub fn median_interval(samples: &[Sample], order: &[usize], sensor: usize) -> Option<f64> {
    let mut last = None;
    let mut dts: Vec<f64> = Vec::new();
    for s in order.iter().filter_map(|&i| samples.get(i)) {
        if s.sensor != sensor {
            continue;
        }
        if let Some(t) = last {
            dts.push(s.t - t);
        }
        last = Some(s.t);
    }
    if dts.is_empty() {
        return None;
    }
    let mid = dts.len() / 2;
    dts.select_nth_unstable_by(mid, f64::total_cmp);
    dts.get(mid).copied()
}

/// The variance factor of a sensor sampled every `dt` for a spec of period `period`:
/// `period / dt`, no less than 1 (a sensor at or slower than the period keeps the spec's
/// variance), and exactly 1 within 0.1% (a log at the spec's rate runs bit for bit as
/// without scaling).
pub fn variance_scale(period: f64, dt: f64) -> f64 {
    let k = period / dt;
    if k.is_finite() && k > 1.001 {
        k
    } else {
        1.0
    }
}

/// Averages the samples of `sensor` among `samples` (the log's, in file order), visited
/// in `order` (time order): the averages in time order, and the statistics.
pub fn average_sensor(
    samples: &[Sample],
    order: &[usize],
    sensor: usize,
    period: f64,
    bound: f64,
) -> (Vec<Averaged>, SensorAverage) {
    let mut a = Averager::new(period, bound);
    let mut out = Vec::new();
    for &i in order {
        if let Some(s) = samples.get(i).filter(|s| s.sensor == sensor) {
            a.push(s, i, &mut out);
        }
    }
    a.flush(sensor, &mut out);
    (out, a.stats)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::by_name;
    use crate::log::SensorLog;
    use crate::run::{self, RunConfig, RunResult};

    /// 2 s at rest of a 250 Hz IMU run by the tracking filter with `config`.
    fn fast_run(config: &str) -> (RunResult, Vec<f64>) {
        let mut log = SensorLog::default();
        for k in 0..=500 {
            let t = f64::from(k) * 0.004;
            log.push(t, "gyro", [0.01, 0.0, 0.0]);
            log.push(t, "accel", [0.0, 0.0, -9.81]);
        }
        let mut f = by_name("tracking").expect("tracking");
        let plan = RunConfig::from_toml(config)
            .expect("config")
            .apply(&mut *f)
            .expect("plan");
        let r = run::run(&mut *f, &log, &plan, &mut |_, _| {}).expect("runs");
        let r_gyro = f.param("r_gyro").expect("r_gyro").to_vec();
        (r, r_gyro)
    }

    #[test]
    fn a_fast_imu_has_its_variances_scaled_or_is_averaged() {
        // scale (the default): every sample a tick, the variance ×10 during the run only.
        let (r, r_gyro) = fast_run("");
        assert_eq!(r.ticks, 501);
        assert_eq!(r_gyro, [1e-4; 3]);
        let gyro = r.imu.iter().find(|i| i.name == "gyro").expect("gyro");
        assert!((gyro.scale - 10.0).abs() < 1e-9 && (gyro.rate - 250.0).abs() < 1e-6);
        assert!(
            r.to_string()
                .contains("`gyro` at 250 Hz, the spec's period 0.04 s: its variance ×10"),
            "{r}"
        );
        // average: the first sample alone, then one tick per 10 samples.
        let (r, _) = fast_run("imu = \"average\"");
        assert_eq!(r.ticks, 51);
        let accel = r.imu.iter().find(|i| i.name == "accel").expect("accel");
        assert_eq!(
            accel.average.as_ref().map(|a| (a.samples, a.averages)),
            Some((501, 51))
        );
        // per_sample: the spec's variance on every sample, nothing reported.
        let (r, _) = fast_run("imu = \"per_sample\"");
        assert_eq!((r.ticks, r.imu.len()), (501, 0));
        // A run that stops (a 10 s gap) leaves the variances as they were too.
        let mut log = SensorLog::default();
        for t in [0.0, 0.004, 0.008, 10.0] {
            log.push(t, "gyro", [0.0; 3]);
        }
        let mut f = by_name("tracking").expect("tracking");
        let plan = RunConfig::default().apply(&mut *f).expect("plan");
        assert!(run::run(&mut *f, &log, &plan, &mut |_, _| {}).is_err());
        assert_eq!(f.param("r_gyro"), Some(&[1e-4; 3][..]));
        // Another reference period, and only the gyro.
        let (r, _) = fast_run("imu_period = 0.02\nimu_sensors = [\"gyro\"]");
        let scales: Vec<(&str, f64)> = r.imu.iter().map(|i| (i.name.as_str(), i.scale)).collect();
        assert_eq!(scales.len(), 1);
        assert!(
            scales[0].0 == "gyro" && (scales[0].1 - 5.0).abs() < 1e-9,
            "{scales:?}"
        );
    }

    fn samples(times: &[f64], value: impl Fn(f64) -> [f64; 3]) -> Vec<Sample> {
        times
            .iter()
            .enumerate()
            .map(|(k, &t)| Sample {
                t,
                sensor: 0,
                v: value(t),
                line: k + 2,
            })
            .collect()
    }

    fn run(s: &[Sample], period: f64, bound: f64) -> (Vec<Averaged>, SensorAverage) {
        let order: Vec<usize> = (0..s.len()).collect();
        average_sensor(s, &order, 0, period, bound)
    }

    #[test]
    fn groups_span_the_period_at_any_rate_and_a_slow_log_is_unchanged() {
        // (rate [Hz], samples per group after the first)
        for (rate, per) in [
            (25.0, 1),
            (60.0, 2),
            (100.0, 4),
            (248.0, 10),
            (250.0, 10),
            (1000.0, 40),
        ] {
            let times: Vec<f64> = (0..=(4.0 * rate) as usize)
                .map(|k| k as f64 / rate)
                .collect();
            let s = samples(&times, |t| [t, 2.0 * t, 1.0]);
            let (out, stats) = run(&s, 0.04, f64::INFINITY);
            assert_eq!(stats.samples as usize, times.len());
            // The first sample alone, then groups of `per` (the last one may be short).
            let full = (times.len() - 1) / per;
            assert!(
                out.len() == 1 + full || out.len() == 2 + full,
                "{rate}: {}",
                out.len()
            );
            for a in &out[1..=full] {
                // A linear signal's mean is its value at the mean time.
                assert!((a.sample.v[0] - a.sample.t).abs() < 1e-12, "{rate}: {a:?}");
                assert!((a.sample.v[1] - 2.0 * a.sample.t).abs() < 1e-12);
            }
            let dt = out[2].sample.t - out[1].sample.t;
            assert!((dt - per as f64 / rate).abs() < 1e-9, "{rate}: {dt}");
        }
        // A 25 Hz log with jitter comes out unchanged, bit for bit, lines kept.
        let times: Vec<f64> = (0..50)
            .map(|k| 0.04 * k as f64 + if k % 3 == 0 { 0.001 } else { 0.0 })
            .collect();
        let s = samples(&times, |t| [t.sin(), -0.0, 1e-300]);
        let (out, _) = run(&s, 0.04, f64::INFINITY);
        assert_eq!(out.len(), s.len());
        for (a, b) in out.iter().zip(&s) {
            assert_eq!(a.sample.t.to_bits(), b.t.to_bits());
            assert_eq!(a.sample.v.map(f64::to_bits), b.v.map(f64::to_bits));
            assert_eq!(a.sample.line, b.line);
        }
    }

    #[test]
    fn missing_and_absurd_values_are_left_out_of_the_mean_and_counted() {
        let times: Vec<f64> = (0..=10).map(|k| f64::from(k) * 0.004).collect();
        let mut s = samples(&times, |_| [1.0, 2.0, 3.0]);
        s[3].v = [f64::NAN, 1e300, 3.0];
        s[4].v = [f64::NAN, f64::NAN, f64::NAN];
        let (out, stats) = run(&s, 0.04, 160.0);
        assert_eq!(out.len(), 2);
        assert_eq!(out[1].sample.v, [1.0, 2.0, 3.0]);
        assert_eq!((stats.missing, stats.out_of_range), ([2, 1, 1], [0, 1, 0]));
        // Every value of an axis missing: the average's axis is missing.
        let mut s = samples(&times[..3], |_| [1.0, 2.0, 3.0]);
        for x in &mut s {
            x.v[2] = f64::NAN;
        }
        let (out, _) = run(&s, 0.04, 160.0);
        assert!(out
            .iter()
            .all(|a| a.sample.v[2].is_nan() && a.sample.v[0] == 1.0));
    }

    #[test]
    fn the_variance_scale_is_the_rate_over_the_spec_rate_and_never_below_one() {
        // (sample interval, scale for a 40 ms period)
        let cases = [
            (0.004, 10.0),
            (0.004032, 0.04 / 0.004032),
            (0.001, 40.0),
            (0.04, 1.0),
            (0.04 - 1e-17, 1.0),
            (0.03999, 1.0),
            (0.14, 1.0),
            (0.0, 1.0),
            (f64::NAN, 1.0),
        ];
        for (dt, want) in cases {
            assert_eq!(variance_scale(0.04, dt), want, "{dt}");
        }
        // The median ignores a dropout and the jitter.
        let times = [0.0, 0.004, 0.0081, 0.012, 0.5, 0.504, 0.5079];
        let s = samples(&times, |_| [0.0; 3]);
        let order: Vec<usize> = (0..s.len()).collect();
        let m = median_interval(&s, &order, 0).expect("a median");
        assert!((m - 0.004).abs() < 1e-3, "{m}");
        assert_eq!(median_interval(&s[..1], &[0], 0), None);
    }

    #[test]
    fn a_gap_ends_the_group_before_it() {
        let times = [0.0, 0.004, 0.008, 1.0, 1.004];
        let s = samples(&times, |t| [t, 0.0, 0.0]);
        let (out, _) = run(&s, 0.04, f64::INFINITY);
        let t: Vec<f64> = out.iter().map(|a| a.sample.t).collect();
        // 0 alone (the first sample), 0.004 and 0.008, then 1.0 alone (it closes its
        // group: a period after the last close), and the last sample at the end.
        assert_eq!(t.len(), 4, "{t:?}");
        assert!((t[1] - 0.006).abs() < 1e-12, "{t:?}");
        assert_eq!((t[2], t[3]), (1.0, 1.004));
    }
}
