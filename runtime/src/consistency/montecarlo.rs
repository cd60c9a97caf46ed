//! Monte Carlo consistency (`estc montecarlo`): one scenario run over many seeds (new
//! sensor noise and magnetometer jitter each time, the same motion and ticks), spread
//! across cores with rayon; per tick, the NEES averaged over the `N` runs, checked
//! against `χ²(N·n) / N`; the NIS pooled over every run. The runs are collected in seed
//! order and summed in that order, so the result is the same bits whatever the number
//! of threads.

use rayon::prelude::*;

use super::{band_stat, chi2, Consistency, Stat};
use crate::experiments::{builtin_filter, run_scenario_checked, Scenario};
use crate::filter::interpreted;
use crate::spec::SpecInfo;
use estimator_spec::model::Estimator;

/// The threads the runs are spread over (rayon's pool: the cores, or
/// `RAYON_NUM_THREADS`).
pub fn threads() -> usize {
    rayon::current_num_threads()
}

/// The runs' consistency, averaged.
#[derive(Clone, Debug, PartialEq)]
pub struct MonteCarlo {
    pub runs: usize,
    /// NEES degrees of freedom.
    pub dof: usize,
    pub t: Vec<f64>,
    /// Per tick, the NEES and the attitude NEES averaged over the runs.
    pub nees: Vec<f64>,
    pub attitude_nees: Vec<f64>,
    /// Per sensor: the NIS per degree of freedom pooled over the runs, and its band.
    pub nis: Vec<(String, Stat)>,
    /// The scenario's scoring start [s]: the summaries start there.
    pub from: f64,
}

/// Runs `s` once per seed of `seeds` (its built-in filter, or `user`'s spec
/// interpreted) in parallel and averages the runs' consistency.
pub fn montecarlo(
    s: &Scenario,
    seeds: &[u64],
    user: Option<&Estimator>,
) -> Result<MonteCarlo, String> {
    if seeds.is_empty() {
        return Err("a Monte Carlo run needs at least one seed".into());
    }
    // The filter is built (for an interpreter: lowered) once; each run gets a fresh copy.
    let (filter, info) = match user {
        Some(spec) => (interpreted(spec), SpecInfo::of(spec)),
        None => builtin_filter(s)?,
    };
    let copies: Vec<_> = seeds
        .iter()
        .map(|&seed| (seed, filter.boxed_clone()))
        .collect();
    let runs: Vec<Consistency> = copies
        .into_par_iter()
        .map(|(seed, f)| {
            let one = Scenario { seed, ..s.clone() };
            run_scenario_checked(&one, f, &info).map(|(_, c)| c)
        })
        .collect::<Result<_, String>>()?;
    average(&runs, s.score_from)
}

/// The per-tick mean of `series` over the runs (all of one length).
fn tick_mean(runs: &[Consistency], series: impl Fn(&Consistency) -> &[f64]) -> Vec<f64> {
    let n = runs.len() as f64;
    let len = runs.first().map_or(0, |r| series(r).len());
    (0..len)
        .map(|k| runs.iter().map(|r| series(r)[k]).sum::<f64>() / n)
        .collect()
}

/// Averages runs of one scenario (the same ticks in each).
pub fn average(runs: &[Consistency], from: f64) -> Result<MonteCarlo, String> {
    let first = runs.first().ok_or("no runs to average")?;
    if runs
        .iter()
        .any(|r| r.t != first.t || r.attitude_nees.len() != first.attitude_nees.len())
    {
        return Err("the runs do not share their ticks: cannot average them per tick".into());
    }
    let mut nis = Vec::new();
    for (k, s) in first.sensors.iter().enumerate() {
        let (mut sum, mut m) = (0.0, 0u64);
        for r in runs {
            for (t, v, rows) in r.sensors.get(k).map_or(&[][..], |s| &s.samples[..]) {
                if *t >= from {
                    sum += v;
                    m += u64::from(*rows);
                }
            }
        }
        let Some(band) = usize::try_from(m)
            .ok()
            .and_then(|m| chi2::mean_band(m, 1.0))
        else {
            continue;
        };
        let count = m as usize;
        let mean = sum / m as f64;
        nis.push((
            s.name.clone(),
            Stat {
                mean,
                band,
                count,
                inside: f64::NAN,
            },
        ));
    }
    Ok(MonteCarlo {
        runs: runs.len(),
        dof: first.dof,
        t: first.t.clone(),
        nees: tick_mean(runs, |r| &r.nees),
        attitude_nees: tick_mean(runs, |r| &r.attitude_nees),
        nis,
        from,
    })
}

impl MonteCarlo {
    /// The time average of the run-averaged `series` (`dof` per run) from `from` on,
    /// with the per-tick band `χ²(N·dof) / N` and the fraction of ticks inside it.
    fn stat(&self, series: &[f64], dof: f64) -> Option<Stat> {
        let band = chi2::mean_band(self.runs, dof)?;
        let kept = self.t.iter().zip(series).filter(|(t, _)| **t >= self.from);
        band_stat(kept.map(|(_, v)| *v), band)
    }

    /// The average NEES against its band.
    pub fn nees(&self) -> Option<Stat> {
        self.stat(&self.nees, self.dof as f64)
    }

    /// The average attitude NEES (3 degrees of freedom) against its band.
    pub fn attitude(&self) -> Option<Stat> {
        self.stat(&self.attitude_nees, 3.0)
    }

    /// A Markdown summary.
    pub fn report(&self, name: &str) -> String {
        use std::fmt::Write as _;
        let show = |s: Option<Stat>| s.map_or("—".to_owned(), |s| s.show());
        let mut md = format!(
            "# Monte Carlo: {name}\n\n{} runs; ticks from {} s. The average NEES per tick \
             over the runs against the band χ²(N·n)/N (N runs, n degrees of freedom): its \
             time average, the band, and the fraction of ticks inside it.\n\n\
             | quantity | n | mean [95 % band], ticks inside |\n|---|---|---|\n\
             | NEES | {} | {} |\n| attitude NEES | 3 | {} |\n",
            self.runs,
            self.from,
            self.dof,
            show(self.nees()),
            show(self.attitude())
        );
        md.push_str("\nNIS per degree of freedom, pooled over the runs:\n\n| sensor | rows fused | mean [95 % band] |\n|---|---|---|\n");
        for (n, s) in &self.nis {
            let _ = writeln!(md, "| {n} | {} | {} |", s.count, s.show());
        }
        md
    }
}
