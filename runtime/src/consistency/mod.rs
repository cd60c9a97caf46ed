//! Consistency of a run against the simulated truth: the NEES (normalised estimation
//! error squared, [`error`] says which error and covariance) at every tick, the
//! attitude's NEES and standard deviations (for the plots' ±3σ envelopes), and the NIS
//! (normalised innovation squared) per sensor sample, with their chi-square 95 % bands
//! ([`chi2`]). [`Recorder`] watches a run from inside the loop
//! ([`crate::run::Observer`]); [`montecarlo`] averages over seeds.
//!
//! The NIS of one sample of a vector sensor is the sum of its rows' `ν²/s`: the rows are
//! fused one after the other, and the sequential scalar innovations of a linear update
//! are independent with these variances, so the sum is the vector NIS, `χ²(m)` for `m`
//! rows fused. A mean over samples is given per degree of freedom (`Σ NIS / Σ m`, 1 when
//! consistent), its band `χ²(Σ m) / Σ m` (consistent innovations are white). The NEES of
//! successive ticks is correlated, so a single run's NEES is checked tick by tick (the
//! fraction of ticks inside the `χ²(n)` band, about 95 % when consistent), and a time
//! average only against the Monte Carlo band (`χ²(N·n) / N` for `N` runs, per tick).

pub mod chi2;
pub mod error;
pub mod montecarlo;

use crate::filter::{DynFilter, Innovation};
use crate::log::Table;
use crate::run::Observer;
use error::{mahalanobis, ErrorMap, Part};

/// One sensor's NIS samples.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SensorNis {
    pub name: String,
    /// Sample time, NIS (sum over its fused rows) and rows fused.
    pub samples: Vec<(f64, f64, u32)>,
}

/// What a [`Recorder`] saw.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Consistency {
    /// Degrees of freedom of the NEES (the error vector's dimension).
    pub dof: usize,
    pub t: Vec<f64>,
    pub nees: Vec<f64>,
    /// The attitude's NEES (3 degrees of freedom) and standard deviations [rad] of its
    /// error rotation vector, per tick (empty without a quaternion with a truth).
    pub attitude_nees: Vec<f64>,
    pub attitude_sigma: Vec<[f64; 3]>,
    pub sensors: Vec<SensorNis>,
}

/// Watches a run: the NEES against `truth` at each tick, the NIS of each sample.
pub struct Recorder<'a> {
    map: ErrorMap,
    truth: &'a Table,
    /// Per filter row, its measurement.
    row_sensor: Vec<usize>,
    pub out: Consistency,
}

impl<'a> Recorder<'a> {
    pub fn new(f: &dyn DynFilter, truth: &'a Table) -> Self {
        let map = ErrorMap::new(f, truth);
        let meas = f.measurements();
        let row_sensor = (0..f.row_count())
            .map(|r| {
                meas.iter()
                    .position(|m| (m.offset..m.offset + m.len).contains(&r))
            })
            .map(|k| k.unwrap_or(usize::MAX))
            .collect();
        let sensors = meas
            .iter()
            .map(|m| SensorNis {
                name: m.name.clone(),
                samples: Vec::new(),
            })
            .collect();
        let dof = map.dof();
        Recorder {
            map,
            truth,
            row_sensor,
            out: Consistency {
                dof,
                sensors,
                ..Consistency::default()
            },
        }
    }

    /// Where the (first) attitude's three components are in the error vector.
    fn attitude_at(&self) -> Option<usize> {
        let mut at = 0;
        for p in &self.map.parts {
            if matches!(p, Part::Attitude { .. }) {
                return Some(at);
            }
            at += if matches!(p, Part::Plain { .. }) {
                1
            } else {
                3
            };
        }
        None
    }
}

impl Observer for Recorder<'_> {
    fn tick(&mut self, t: f64, f: &dyn DynFilter) {
        let (e, c) = self.map.error_of(f, self.truth, t);
        if let Some(a) = self.attitude_at() {
            let ea = e.rows(a, 3).into_owned();
            let ca = c.view((a, a), (3, 3)).into_owned();
            self.out
                .attitude_sigma
                .push([0, 1, 2].map(|k| ca[(k, k)].max(0.0).sqrt()));
            self.out.attitude_nees.push(mahalanobis(&ea, ca));
        }
        self.out.t.push(t);
        self.out.nees.push(mahalanobis(&e, c));
    }

    fn innovation(&mut self, row: usize, t: f64, i: Innovation) {
        let Some(s) = self
            .row_sensor
            .get(row)
            .and_then(|&k| self.out.sensors.get_mut(k))
        else {
            return;
        };
        let nis = i.nu * i.nu / i.s;
        match s.samples.last_mut() {
            Some((ts, sum, m)) if *ts == t => {
                *sum += nis;
                *m += 1;
            }
            _ => s.samples.push((t, nis, 1)),
        }
    }
}

/// A mean and its 95 % band.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stat {
    pub mean: f64,
    pub band: (f64, f64),
    /// Values averaged (ticks, or sensor rows fused).
    pub count: usize,
    /// The fraction of ticks inside the per-tick band (NEES; `NaN` for a NIS).
    pub inside: f64,
}

impl Stat {
    /// `mean [lo, hi]` (and the fraction inside the per-tick band when known).
    pub fn show(&self) -> String {
        let (lo, hi) = self.band;
        let base = format!("{:.3} [{:.3}, {:.3}]", self.mean, lo, hi);
        if self.inside.is_nan() {
            base
        } else {
            format!("{base}, {:.0} % in", 100.0 * self.inside)
        }
    }

    /// Whether the mean is inside its band.
    pub fn within(&self) -> bool {
        self.mean >= self.band.0 && self.mean <= self.band.1
    }
}

/// A run's consistency from `from` seconds on.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// The NEES (`dof` degrees of freedom): its mean over the ticks, the per-tick band.
    pub nees: Option<Stat>,
    pub dof: usize,
    pub attitude: Option<Stat>,
    /// Per sensor with fused samples: the mean NIS per degree of freedom and its band.
    pub nis: Vec<(String, Stat)>,
}

/// The mean of the finite `values` and the fraction inside the one-tick band of `dof`.
fn tick_stat(values: impl Iterator<Item = f64>, dof: f64) -> Option<Stat> {
    band_stat(values, chi2::band(dof)?)
}

/// The mean of the finite `values` and the fraction inside `band`.
fn band_stat(values: impl Iterator<Item = f64>, band: (f64, f64)) -> Option<Stat> {
    let v: Vec<f64> = values.filter(|v| v.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    let inside = v.iter().filter(|x| (band.0..=band.1).contains(*x)).count();
    Some(Stat {
        mean: v.iter().sum::<f64>() / v.len() as f64,
        band,
        count: v.len(),
        inside: inside as f64 / v.len() as f64,
    })
}

impl Consistency {
    /// The values of `series` at the ticks at or after `from`.
    fn after<'s>(&'s self, series: &'s [f64], from: f64) -> impl Iterator<Item = f64> + 's {
        self.t
            .iter()
            .zip(series)
            .filter(move |(t, _)| **t >= from)
            .map(|(_, v)| *v)
    }

    /// The summary over the ticks and samples at or after `from` seconds.
    pub fn summary(&self, from: f64) -> Summary {
        let nis = self
            .sensors
            .iter()
            .filter_map(|s| {
                let kept = s.samples.iter().filter(|(t, ..)| *t >= from);
                let (sum, m) =
                    kept.fold((0.0, 0u64), |(a, b), (_, v, k)| (a + v, b + u64::from(*k)));
                let band = chi2::mean_band(usize::try_from(m).ok()?, 1.0)?;
                let stat = Stat {
                    mean: sum / m as f64,
                    band,
                    count: m as usize,
                    inside: f64::NAN,
                };
                Some((s.name.clone(), stat))
            })
            .collect();
        Summary {
            nees: tick_stat(self.after(&self.nees, from), self.dof as f64),
            dof: self.dof,
            attitude: tick_stat(self.after(&self.attitude_nees, from), 3.0),
            nis,
        }
    }
}

#[cfg(test)]
mod tests;
