//! Estimates against the truth: attitude error (the rotation angle between estimated and
//! true attitude), rate error, final bias error, for runs on simulated data.

use crate::log::Table;
use crate::math::attitude_error;

/// Errors of one run over the ticks at or after `from` seconds.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Score {
    /// Ticks scored.
    pub ticks: usize,
    /// RMS attitude error [deg].
    pub attitude_rms_deg: f64,
    /// Largest attitude error [deg].
    pub attitude_max_deg: f64,
    /// RMS body-rate error per axis [rad/s] (`NaN` when the filter has no `w`).
    pub rate_rms: [f64; 3],
    /// Gyro bias error per axis at the last tick [rad/s] (`NaN` without `b_g`).
    pub bias_error: [f64; 3],
    /// Filter variance of each gyro bias at the first and last scored tick.
    pub bias_var_first: [f64; 3],
    pub bias_var_last: [f64; 3],
}

fn cols(t: &Table, names: &[String]) -> Option<Vec<usize>> {
    names.iter().map(|n| t.column(n)).collect()
}

fn names(block: &str, n: usize) -> Vec<String> {
    (0..n).map(|i| format!("{block}_{i}")).collect()
}

/// Scores `est` (an estimate table) against `truth` (interpolated at the estimate times).
pub fn score(est: &Table, truth: &Table, from: f64) -> Result<Score, String> {
    let q = names("q", 4);
    let (Some(eq), Some(tq)) = (cols(est, &q), cols(truth, &q)) else {
        return Err("both tables need q_0..q_3".into());
    };
    let w = names("w", 3);
    let b = names("b_g", 3);
    let vb: Vec<String> = b.iter().map(|n| format!("var_{n}")).collect();
    let (ew, tw) = (cols(est, &w), cols(truth, &w));
    let (eb, tb, evb) = (cols(est, &b), cols(truth, &b), cols(est, &vb));
    let mut s = Score {
        rate_rms: [f64::NAN; 3],
        bias_error: [f64::NAN; 3],
        bias_var_first: [f64::NAN; 3],
        bias_var_last: [f64::NAN; 3],
        ..Score::default()
    };
    let (mut att2, mut rate2) = (0.0, [0.0; 3]);
    let mut first = true;
    for (t, row) in est.t.iter().zip(&est.rows) {
        if *t < from {
            continue;
        }
        let get = |c: &[usize]| -> Vec<f64> {
            c.iter()
                .map(|&i| row.get(i).copied().unwrap_or(f64::NAN))
                .collect()
        };
        let tru = |c: &[usize]| -> Vec<f64> {
            c.iter()
                .map(|&i| truth.at(i, *t).unwrap_or(f64::NAN))
                .collect()
        };
        let (qe, qt) = (get(&eq), tru(&tq));
        let e =
            attitude_error([qe[0], qe[1], qe[2], qe[3]], [qt[0], qt[1], qt[2], qt[3]]).to_degrees();
        att2 += e * e;
        s.attitude_max_deg = s.attitude_max_deg.max(e);
        if let (Some(ew), Some(tw)) = (&ew, &tw) {
            let (a, b) = (get(ew), tru(tw));
            for k in 0..3 {
                rate2[k] += (a[k] - b[k]).powi(2);
            }
        }
        if let (Some(eb), Some(tb)) = (&eb, &tb) {
            let (a, b) = (get(eb), tru(tb));
            for k in 0..3 {
                s.bias_error[k] = a[k] - b[k];
            }
        }
        if let Some(evb) = &evb {
            let v = get(evb);
            for (k, &vk) in v.iter().enumerate().take(3) {
                if first {
                    s.bias_var_first[k] = vk;
                }
                s.bias_var_last[k] = vk;
            }
        }
        first = false;
        s.ticks += 1;
    }
    if s.ticks == 0 {
        return Err(format!("no estimate at or after {from} s"));
    }
    let n = s.ticks as f64;
    s.attitude_rms_deg = (att2 / n).sqrt();
    if ew.is_some() && tw.is_some() {
        s.rate_rms = rate2.map(|r| (r / n).sqrt());
    }
    Ok(s)
}
