//! The curves of the figures that show an error against the truth ([`crate::plot`]):
//! the attitude error in degrees — roll, pitch and yaw of the rotation from the truth to
//! the estimate ([`crate::compare::attitude_error`], which takes the error quaternion
//! with a positive scalar part: the estimate's sign aligned with the truth's) — with its
//! ±3σ envelope from P (the rotation vector's standard deviations of
//! [`crate::consistency`], which need P's off-diagonal terms: drawn when the run was
//! watched, not from an estimate file's diagonal); a block's error `x̂ − x` (rates and
//! biases in °/s) with ±3σ from its `var_` columns; without a truth, the estimated roll,
//! pitch and yaw. And the consistency figure: NEES and NIS against their bands.

use plotters::style::RGBColor;

use crate::compare::attitude_error;
use crate::consistency::montecarlo::MonteCarlo;
use crate::consistency::{chi2, Consistency};
use crate::log::Table;
use crate::plot::Panel;

/// At most this many points per curve (rows are decimated evenly).
const MAX_POINTS: usize = 2000;

const ESTIMATE: RGBColor = RGBColor(0, 0, 200);
const ENVELOPE: RGBColor = RGBColor(150, 150, 150);
const BAND: RGBColor = RGBColor(200, 0, 0);

/// One panel's data: the error (or estimate) and, when known, its +3σ bound (the
/// envelope is ± that).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ErrorSeries {
    pub caption: String,
    pub points: Vec<(f64, f64)>,
    pub sigma3: Vec<(f64, f64)>,
}

impl ErrorSeries {
    /// The panel: the envelope (±3σ, grey) under the error (blue). The envelope is
    /// drawn up to [`Self::limit`] (beyond it, at the edge): the initial variances would
    /// otherwise set the axis and flatten the error.
    pub fn panel(&self) -> Panel {
        let limit = self.limit();
        let plus: Vec<(f64, f64)> = self
            .sigma3
            .iter()
            .map(|&(t, s)| (t, s.min(limit)))
            .collect();
        let minus = plus.iter().map(|&(t, s)| (t, -s)).collect();
        Panel {
            caption: self.caption.clone(),
            curves: vec![
                (plus, ENVELOPE),
                (minus, ENVELOPE),
                (self.points.clone(), ESTIMATE),
            ],
        }
    }

    /// The envelope's drawn extent: 1.2 × the larger of the largest error and the
    /// largest envelope after the first tenth of the run.
    pub fn limit(&self) -> f64 {
        let max =
            |v: &mut dyn Iterator<Item = f64>| v.filter(|x| x.is_finite()).fold(0.0, f64::max);
        let err = max(&mut self.points.iter().map(|p| p.1.abs()));
        let skip = self.sigma3.len() / 10;
        let env = max(&mut self.sigma3.iter().skip(skip).map(|p| p.1));
        1.2 * err.max(env)
    }
}

/// The rows of `t` to plot: every `step`-th, at most [`MAX_POINTS`].
fn picked(len: usize) -> impl Iterator<Item = usize> {
    (0..len).step_by(len.div_ceil(MAX_POINTS).max(1))
}

/// The columns `<block>_0..<block>_{n-1}` of `t`.
fn cols(t: &Table, block: &str, n: usize) -> Option<Vec<usize>> {
    (0..n).map(|i| t.column(&format!("{block}_{i}"))).collect()
}

const AXES: [&str; 3] = ["roll", "pitch", "yaw"];

/// Roll, pitch and yaw of the error from `truth` to `est` [°], with ±3σ from
/// `checks`' attitude deviations when it watched the run that wrote `est` (the same
/// ticks), then the error's angle. `None` without a quaternion `q` in both tables.
pub fn attitude_errors(
    est: &Table,
    truth: &Table,
    checks: Option<&Consistency>,
) -> Option<Vec<ErrorSeries>> {
    let (qe, qt) = (cols(est, "q", 4)?, cols(truth, "q", 4)?);
    let sigma = checks.filter(|c| c.t == est.t && c.attitude_sigma.len() == est.t.len());
    let mut out: Vec<ErrorSeries> = AXES
        .iter()
        .map(|a| ErrorSeries {
            caption: format!("{a} error [°]: estimate − truth (blue), ±3σ from P (grey)"),
            ..ErrorSeries::default()
        })
        .collect();
    out.push(ErrorSeries {
        caption: "error angle [°]: the rotation from the truth to the estimate (large errors \
                  wrap roll and yaw at ±180°)"
            .into(),
        ..ErrorSeries::default()
    });
    for k in picked(est.t.len()) {
        let t = est.t[k];
        let q =
            |c: &[usize]| [0, 1, 2, 3].map(|i| est.rows[k].get(c[i]).copied().unwrap_or(f64::NAN));
        let r = [0, 1, 2, 3].map(|i| truth.at(qt[i], t).unwrap_or(f64::NAN));
        let e = attitude_error(q(&qe), r);
        for (axis, s) in out.iter_mut().enumerate() {
            s.points.push((t, e[axis]));
            if let (Some(c), true) = (sigma, axis < 3) {
                s.sigma3
                    .push((t, 3.0 * c.attitude_sigma[k][axis].to_degrees()));
            }
        }
    }
    Some(out)
}

/// The estimated roll, pitch and yaw [°] (no truth to compare with).
pub fn attitude_angles(est: &Table) -> Option<Vec<ErrorSeries>> {
    let qe = cols(est, "q", 4)?;
    let mut out: Vec<ErrorSeries> = AXES
        .iter()
        .map(|a| ErrorSeries {
            caption: format!("{a} [°] (estimate)"),
            ..ErrorSeries::default()
        })
        .collect();
    for k in picked(est.t.len()) {
        let q = [0, 1, 2, 3].map(|i| est.rows[k].get(qe[i]).copied().unwrap_or(f64::NAN));
        let e = crate::math::euler_deg(q);
        for (axis, s) in out.iter_mut().enumerate() {
            s.points.push((est.t[k], e[axis]));
        }
    }
    Some(out)
}

/// Each element of `block` (`n` of them): `(x̂ − x)·scale` with ±3σ from its `var_`
/// column (times `scale`), `unit` in the caption. `None` unless both tables have it.
pub fn block_errors(
    est: &Table,
    truth: &Table,
    (block, n): (&str, usize),
    scale: f64,
    unit: &str,
) -> Option<Vec<ErrorSeries>> {
    let (ce, ct) = (cols(est, block, n)?, cols(truth, block, n)?);
    let var = cols(est, &format!("var_{block}"), n);
    let mut out = Vec::new();
    for i in 0..n {
        let mut s = ErrorSeries {
            caption: format!(
                "{block}_{i} error [{unit}]: estimate − truth (blue), ±3σ from P (grey)"
            ),
            ..ErrorSeries::default()
        };
        for k in picked(est.t.len()) {
            let (t, row) = (est.t[k], &est.rows[k]);
            let x = row.get(ce[i]).copied().unwrap_or(f64::NAN);
            s.points
                .push((t, (x - truth.at(ct[i], t).unwrap_or(f64::NAN)) * scale));
            if let Some(v) = var.as_ref().and_then(|v| row.get(v[i])) {
                s.sigma3.push((t, 3.0 * v.max(0.0).sqrt() * scale));
            }
        }
        out.push(s);
    }
    Some(out)
}

/// `log10` of the positive values, other points dropped.
fn log10(points: impl Iterator<Item = (f64, f64)>) -> Vec<(f64, f64)> {
    points
        .filter(|(_, v)| *v > 0.0 && v.is_finite())
        .map(|(t, v)| (t, v.log10()))
        .collect()
}

/// A horizontal band `[lo, hi]` over `t0..t1` in `log10`, as two curves.
fn band_lines((lo, hi): (f64, f64), t0: f64, t1: f64) -> [(Vec<(f64, f64)>, RGBColor); 2] {
    [lo, hi].map(|v| (log10([(t0, v), (t1, v)].into_iter()), BAND))
}

/// Samples per point of the NIS figure's moving mean.
pub const NIS_WINDOW: usize = 25;

/// The consistency figure's panels: the NEES and the attitude NEES per tick against the
/// single-tick band, and each sensor's NIS per degree of freedom averaged over
/// [`NIS_WINDOW`] samples against that mean's band (all in `log10`).
pub fn consistency_panels(c: &Consistency) -> Vec<Panel> {
    let (t0, t1) = match (c.t.first(), c.t.last()) {
        (Some(a), Some(b)) => (*a, *b),
        _ => return Vec::new(),
    };
    let mut out = Vec::new();
    let mut tick = |caption: String, values: &[f64], dof: f64| {
        let Some(b) = chi2::band(dof) else { return };
        let points = log10(picked(values.len()).map(|k| (c.t[k], values[k])));
        let [lo, hi] = band_lines(b, t0, t1);
        out.push(Panel {
            caption,
            curves: vec![lo, hi, (points, ESTIMATE)],
        });
    };
    tick(
        format!("log10 NEES ({} dof; blue) and its 95 % band (red)", c.dof),
        &c.nees,
        c.dof as f64,
    );
    if !c.attitude_nees.is_empty() {
        tick(
            "log10 attitude NEES (3 dof) and its 95 % band".into(),
            &c.attitude_nees,
            3.0,
        );
    }
    for s in c.sensors.iter().filter(|s| s.samples.len() >= NIS_WINDOW) {
        let rows = s.samples.iter().map(|x| x.2).max().unwrap_or(1);
        let Some(b) = chi2::mean_band(NIS_WINDOW, f64::from(rows)) else {
            continue;
        };
        let b = (b.0 / f64::from(rows), b.1 / f64::from(rows));
        let means = s.samples.windows(NIS_WINDOW).map(|w| {
            let (sum, m) = w.iter().fold((0.0, 0u32), |(a, b), x| (a + x.1, b + x.2));
            (w[NIS_WINDOW - 1].0, sum / f64::from(m.max(1)))
        });
        let step = s.samples.len().div_ceil(MAX_POINTS).max(1);
        let [lo, hi] = band_lines(b, t0, t1);
        out.push(Panel {
            caption: format!(
                "log10 NIS of {} per dof, mean of {NIS_WINDOW} samples, and its 95 % band",
                s.name
            ),
            curves: vec![lo, hi, (log10(means.step_by(step)), ESTIMATE)],
        });
    }
    out
}

/// `estc montecarlo`'s figure: the run-averaged NEES and attitude NEES per tick against
/// the band of an average of `N` runs, `χ²(N·n) / N` (in `log10`).
pub fn write_montecarlo(mc: &MonteCarlo, file: &std::path::Path) -> Result<(), String> {
    let (t0, t1) = match (mc.t.first(), mc.t.last()) {
        (Some(a), Some(b)) => (*a, *b),
        _ => return Err("no ticks to plot".into()),
    };
    let mut panels = Vec::new();
    for (name, values, dof) in [
        ("NEES", &mc.nees, mc.dof as f64),
        ("attitude NEES", &mc.attitude_nees, 3.0),
    ] {
        let Some(b) = chi2::mean_band(mc.runs, dof) else {
            continue;
        };
        if values.is_empty() {
            continue;
        }
        let points = log10(picked(values.len()).map(|k| (mc.t[k], values[k])));
        let [lo, hi] = band_lines(b, t0, t1);
        panels.push(Panel {
            caption: format!(
                "log10 {name} ({dof} dof) averaged over {} runs (blue), its 95 % band (red)",
                mc.runs
            ),
            curves: vec![lo, hi, (points, ESTIMATE)],
        });
    }
    let title = "Monte Carlo: average NEES per tick against the band χ²(N·n)/N";
    crate::atomic::replace(file, |tmp, _| {
        crate::plot::write_panels(tmp, title, &panels)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{quat_exp, quat_mul};

    fn table(columns: &[&str], rows: Vec<Vec<f64>>) -> Table {
        let mut t = Table::new(columns.iter().map(|c| (*c).to_owned()).collect());
        t.t = (0..rows.len()).map(|k| k as f64).collect();
        t.rows = rows;
        t
    }

    /// An estimate 2° off in roll, pitch or yaw (a body rotation after the truth) reads
    /// 2° on that axis and 0 on the others (and an angle of 2°), whether the truth is level or turned 120°
    /// about (1, 1, 1), and whatever the estimate's sign (aligned with the truth's); with
    /// a recorder's 0.01 rad deviations the envelope is 3 × 0.573° = 1.719°.
    #[test]
    fn the_attitude_error_is_sign_aligned_in_degrees_with_its_envelope() {
        let d = 2f64.to_radians();
        let turned = quat_exp([1.2092; 3]);
        for truth in [[1.0, 0.0, 0.0, 0.0], turned] {
            for axis in 0..3 {
                for sign in [1.0, -1.0] {
                    let mut v = [0.0; 3];
                    v[axis] = d;
                    let qe = quat_mul(truth, quat_exp(v)).map(|x| sign * x);
                    let est = table(&["q_0", "q_1", "q_2", "q_3"], vec![qe.to_vec(); 2]);
                    let tru = table(&["q_0", "q_1", "q_2", "q_3"], vec![truth.to_vec(); 2]);
                    let checks = Consistency {
                        t: est.t.clone(),
                        attitude_sigma: vec![[0.01; 3]; 2],
                        ..Consistency::default()
                    };
                    let s = attitude_errors(&est, &tru, Some(&checks)).expect("series");
                    assert_eq!(s.len(), 4);
                    for (k, series) in s.iter().enumerate() {
                        let want = if k == axis || k == 3 { 2.0 } else { 0.0 };
                        let got = series.points[1].1;
                        assert!((got - want).abs() < 1e-3, "{truth:?} {axis} {sign}: {got}");
                        if k < 3 {
                            assert!((series.sigma3[1].1 - 1.7189).abs() < 1e-4);
                        }
                    }
                    assert!(s[3].sigma3.is_empty(), "the angle has no envelope");
                }
            }
        }
    }

    /// Without a truth, the estimate's own roll, pitch and yaw, whatever its sign.
    #[test]
    fn without_a_truth_the_attitude_is_its_euler_angles() {
        let q = quat_exp([0.0, 0.0, 30f64.to_radians()]);
        let est = table(
            &["q_0", "q_1", "q_2", "q_3"],
            vec![q.to_vec(), q.map(|v| -v).to_vec()],
        );
        let s = attitude_angles(&est).expect("series");
        for row in 0..2 {
            let got = [0, 1, 2].map(|k| s[k].points[row].1);
            assert!(got[0].abs() < 1e-9 && got[1].abs() < 1e-9, "{got:?}");
            assert!((got[2] - 30.0).abs() < 1e-9, "{got:?}");
        }
        assert!(s.iter().all(|x| x.sigma3.is_empty()));
    }

    /// Rates and biases: `(x̂ − x)` in °/s, ±3σ from the variance column; the envelope
    /// is drawn up to 1.2 × the larger of the error and the envelope after the first tenth.
    #[test]
    fn block_errors_are_in_degrees_per_second_with_three_sigma() {
        let cols = ["w_0", "w_1", "w_2", "var_w_0", "var_w_1", "var_w_2"];
        let rows: Vec<Vec<f64>> = (0..20)
            .map(|k| {
                let var = if k == 0 { 1.0 } else { 1e-4 };
                vec![0.01, 0.0, -0.02, var, var, var]
            })
            .collect();
        let est = table(&cols, rows);
        let tru = table(&["w_0", "w_1", "w_2"], vec![vec![0.0; 3]; 20]);
        let s = block_errors(&est, &tru, ("w", 3), 1f64.to_degrees(), "°/s").expect("series");
        let deg = 1f64.to_degrees();
        for (i, want) in [0.01, 0.0, -0.02].iter().enumerate() {
            assert!((s[i].points[5].1 - want * deg).abs() < 1e-12);
            assert!((s[i].sigma3[5].1 - 0.03 * deg).abs() < 1e-12);
            assert!((s[i].limit() - 1.2 * (0.03f64).max(want.abs()) * deg).abs() < 1e-12);
        }
        let drawn = &s[0].panel().curves[0].0;
        assert!(
            (drawn[0].1 - s[0].limit()).abs() < 1e-12,
            "the first 3σ (172°/s) clipped"
        );
        let none = block_errors(&est, &tru, ("b_g", 3), 1.0, "");
        assert!(none.is_none());
    }
}
