//! `estc compare`: an estimate against a reference (the onboard estimate an import wrote,
//! or a simulation's truth), both tables with `q_0..q_3` and optionally `r_0..r_2`.
//!
//! The reference is brought onto the estimate's times (no extrapolation: only estimate
//! times within the reference's span, between two reference samples at most
//! [`MAX_REFERENCE_GAP`] apart): attitude by slerp, position linearly (only between two
//! finite samples). The attitude error is the rotation `δq = q_ref* ⊗ q_est` (from the
//! reference's body axes to the estimate's), its sign chosen with `δq_0 ≥ 0` so that `q`
//! and `−q` are the same attitude; reported as its angle `2·atan2(|δv|, δq_0)` and as
//! the roll, pitch and yaw (ZYX Euler angles, MODEL.md's body axes) of `δq`. The
//! position error is `r_est − r_ref` in NED. Each as RMS and largest magnitude over the
//! window `--from`/`--to`.

use std::fmt;
use std::path::Path;

use plotters::style::{BLACK, BLUE, GREEN, RED};

use crate::log::Table;
use crate::math::{conj, euler_deg, normalize4, quat_mul, Quat, V3};
use crate::plot::{write_panels, Panel};

/// The longest span between two reference samples that is interpolated over [s].
pub const MAX_REFERENCE_GAP: f64 = 1.0;

/// The times compared: `from ≤ t ≤ to`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Window {
    pub from: f64,
    pub to: f64,
}

impl Window {
    /// From the command line's optional bounds (finite, `from < to`).
    pub fn new(from: Option<f64>, to: Option<f64>) -> Result<Self, String> {
        let w = Window {
            from: from.unwrap_or(f64::NEG_INFINITY),
            to: to.unwrap_or(f64::INFINITY),
        };
        for (name, v) in [("--from", from), ("--to", to)] {
            if v.is_some_and(|v| !v.is_finite()) {
                return Err(format!("{name}: expected a finite time in seconds"));
            }
        }
        if w.from >= w.to {
            return Err(format!(
                "--from {} is not before --to {}: an empty window",
                w.from, w.to
            ));
        }
        Ok(w)
    }

    fn contains(&self, t: f64) -> bool {
        self.from <= t && t <= self.to
    }
}

/// RMS and largest magnitude of a series.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stats {
    pub rms: f64,
    pub max: f64,
}

fn stats(values: impl Iterator<Item = f64>) -> Stats {
    let (mut sum2, mut max, mut n) = (0.0, 0.0f64, 0usize);
    for v in values {
        sum2 += v * v;
        max = max.max(v.abs());
        n += 1;
    }
    Stats {
        rms: if n > 0 {
            (sum2 / n as f64).sqrt()
        } else {
            f64::NAN
        },
        max: if n > 0 { max } else { f64::NAN },
    }
}

/// The errors of an estimate against a reference.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Comparison {
    /// Estimate times in the window.
    pub in_window: usize,
    /// Attitude errors: time, then roll, pitch, yaw and angle [°].
    pub attitude: Vec<(f64, [f64; 4])>,
    /// Position errors `r_est − r_ref` [m] where both have a position: time, N, E, D.
    pub position: Vec<(f64, V3)>,
}

impl Comparison {
    /// Roll, pitch, yaw and angle.
    pub fn attitude_stats(&self) -> [Stats; 4] {
        [0, 1, 2, 3].map(|i| stats(self.attitude.iter().map(|(_, e)| e[i])))
    }

    /// North, east, down and the norm.
    pub fn position_stats(&self) -> [Stats; 4] {
        let norm = |e: &V3| crate::math::norm(*e);
        [
            stats(self.position.iter().map(|(_, e)| e[0])),
            stats(self.position.iter().map(|(_, e)| e[1])),
            stats(self.position.iter().map(|(_, e)| e[2])),
            stats(self.position.iter().map(|(_, e)| norm(e))),
        ]
    }
}

/// `a` to `b` by the fraction `w` along the shorter arc.
pub fn slerp(a: Quat, b: Quat, w: f64) -> Quat {
    let (a, mut b) = (normalize4(a), normalize4(b));
    let mut d: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
    if d < 0.0 {
        b = b.map(|v| -v);
        d = -d;
    }
    // b = cos θ a + sin θ u with u ⟂ a: sin θ as |b − (a·b) a| keeps its precision for
    // small angles (acos of a dot product near 1 does not).
    let perp = [0, 1, 2, 3].map(|i| b[i] - d * a[i]);
    let s = perp.iter().map(|v| v * v).sum::<f64>().sqrt();
    if s < 1e-12 {
        return normalize4([0, 1, 2, 3].map(|i| a[i] + w * (b[i] - a[i])));
    }
    let theta = s.atan2(d);
    let (sa, sb) = (((1.0 - w) * theta).sin(), (w * theta).sin());
    normalize4([0, 1, 2, 3].map(|i| (sa * a[i] + sb * b[i]) / s))
}

/// Roll, pitch, yaw and angle [°] of the rotation from `reference` to `estimate`.
pub fn attitude_error(estimate: Quat, reference: Quat) -> [f64; 4] {
    let mut d = quat_mul(conj(normalize4(reference)), normalize4(estimate));
    if d[0] < 0.0 {
        d = d.map(|v| -v);
    }
    let [roll, pitch, yaw] = euler_deg(d);
    let [w, x, y, z] = d;
    let angle = 2.0 * (x * x + y * y + z * z).sqrt().atan2(w);
    [roll, pitch, yaw, angle.to_degrees()]
}

/// The columns `<block>_0..<block>_{n-1}` of `t`.
fn cols(t: &Table, block: &str, n: usize) -> Option<Vec<usize>> {
    (0..n).map(|i| t.column(&format!("{block}_{i}"))).collect()
}

/// A reference table sorted by time (rows whose time is not finite dropped).
struct Sorted<'a> {
    t: Vec<f64>,
    rows: Vec<&'a [f64]>,
}

impl<'a> Sorted<'a> {
    fn new(table: &'a Table) -> Self {
        let mut idx: Vec<usize> = (0..table.t.len())
            .filter(|&k| table.t[k].is_finite())
            .collect();
        idx.sort_by(|&a, &b| table.t[a].total_cmp(&table.t[b]));
        Sorted {
            t: idx.iter().map(|&k| table.t[k]).collect(),
            rows: idx.iter().map(|&k| table.rows[k].as_slice()).collect(),
        }
    }

    /// The two samples around `t` (the same one twice at an exact time) and the fraction
    /// of the way from the first to the second, if at most [`MAX_REFERENCE_GAP`] apart.
    fn around(&self, t: f64) -> Option<(&'a [f64], &'a [f64], f64)> {
        let k = self.t.partition_point(|&x| x < t);
        let b = *self.rows.get(k)?;
        if self.t[k] == t {
            return Some((b, b, 0.0));
        }
        let a = *self.rows.get(k.checked_sub(1)?)?;
        let (ta, tb) = (self.t[k - 1], self.t[k]);
        (tb - ta <= MAX_REFERENCE_GAP).then_some((a, b, (t - ta) / (tb - ta)))
    }
}

fn pick<const N: usize>(row: &[f64], c: &[usize]) -> Option<[f64; N]> {
    let mut out = [0.0; N];
    for (o, &i) in out.iter_mut().zip(c) {
        *o = *row.get(i)?;
    }
    out.iter().all(|v| v.is_finite()).then_some(out)
}

/// Compares `est` with `reference` over `window` (see the module documentation). An
/// error when either has no attitude columns or no estimate time can be compared.
pub fn compare(est: &Table, reference: &Table, window: &Window) -> Result<Comparison, String> {
    let (Some(eq), Some(rq)) = (cols(est, "q", 4), cols(reference, "q", 4)) else {
        return Err("both files need the attitude columns q_0, q_1, q_2, q_3".into());
    };
    let positions = cols(est, "r", 3).zip(cols(reference, "r", 3));
    let sorted = Sorted::new(reference);
    let mut c = Comparison::default();
    for (&t, row) in est.t.iter().zip(&est.rows) {
        if !window.contains(t) {
            continue;
        }
        c.in_window += 1;
        let Some((a, b, w)) = sorted.around(t) else {
            continue;
        };
        if let (Some(q), Some(qa), Some(qb)) = (pick(row, &eq), pick(a, &rq), pick(b, &rq)) {
            c.attitude.push((t, attitude_error(q, slerp(qa, qb, w))));
        }
        if let Some((er, rr)) = &positions {
            if let (Some(r), Some(ra), Some(rb)) =
                (pick::<3>(row, er), pick::<3>(a, rr), pick::<3>(b, rr))
            {
                let rf = [0, 1, 2].map(|i| ra[i] + w * (rb[i] - ra[i]));
                c.position.push((t, [0, 1, 2].map(|i| r[i] - rf[i])));
            }
        }
    }
    if c.attitude.is_empty() {
        return Err(format!(
            "no estimate time to compare: {} estimate times in the window, none within the \
             reference's times ({}) with reference samples at most {MAX_REFERENCE_GAP} s apart",
            c.in_window,
            match (sorted.t.first(), sorted.t.last()) {
                (Some(a), Some(b)) => format!("{a}–{b} s"),
                _ => "none".to_owned(),
            }
        ));
    }
    Ok(c)
}

impl fmt::Display for Comparison {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (t0, t1) = match (self.attitude.first(), self.attitude.last()) {
            (Some(a), Some(b)) => (a.0, b.0),
            _ => (f64::NAN, f64::NAN),
        };
        writeln!(
            f,
            "compared {t0:.3}–{t1:.3} s: {} estimate times ({} in the window)",
            self.attitude.len(),
            self.in_window
        )?;
        writeln!(
            f,
            "attitude error (the rotation from the reference to the estimate) [°]\n{:<8}{:>10}{:>10}",
            "", "RMS", "max"
        )?;
        for (name, s) in ["roll", "pitch", "yaw", "angle"]
            .iter()
            .zip(self.attitude_stats())
        {
            writeln!(f, "{name:<8}{:>10.3}{:>10.3}", s.rms, s.max)?;
        }
        if self.position.is_empty() {
            return writeln!(f, "position: not in both files");
        }
        writeln!(
            f,
            "position error (estimate − reference, NED) [m], {} times\n{:<8}{:>10}{:>10}",
            self.position.len(),
            "",
            "RMS",
            "max"
        )?;
        for (name, s) in ["north", "east", "down", "norm"]
            .iter()
            .zip(self.position_stats())
        {
            writeln!(f, "{name:<8}{:>10.3}{:>10.3}", s.rms, s.max)?;
        }
        Ok(())
    }
}

/// At most this many points per curve.
const MAX_POINTS: usize = 4000;

fn curve<T>(v: &[(f64, T)], get: impl Fn(&T) -> f64) -> Vec<(f64, f64)> {
    let step = v.len().div_ceil(MAX_POINTS).max(1);
    v.iter().step_by(step).map(|(t, e)| (*t, get(e))).collect()
}

/// The errors over time as a PNG: roll, pitch, yaw (and the angle) [°], and the position
/// errors [m] when there are any; written whole or not at all.
pub fn plot_errors(c: &Comparison, file: &Path) -> Result<(), String> {
    let mut panels = vec![Panel {
        caption: "attitude error [°]: roll blue, pitch green, yaw red, angle black".into(),
        curves: vec![
            (curve(&c.attitude, |e| e[3]), BLACK),
            (curve(&c.attitude, |e| e[0]), BLUE),
            (curve(&c.attitude, |e| e[1]), GREEN),
            (curve(&c.attitude, |e| e[2]), RED),
        ],
    }];
    for (i, axis) in ["north", "east", "down"].iter().enumerate() {
        if !c.position.is_empty() {
            panels.push(Panel {
                caption: format!("position error {axis} [m]"),
                curves: vec![(curve(&c.position, |e| e[i]), BLUE)],
            });
        }
    }
    crate::atomic::replace(file, |tmp, _| {
        write_panels(tmp, "estimate − reference", &panels)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::quat_exp;

    /// A reference turning about a tilted axis, 10 s at 100 Hz.
    fn reference() -> Table {
        let mut t = Table::new((0..4).map(|i| format!("q_{i}")).collect());
        for k in 0..=1000 {
            let s = f64::from(k) * 0.01;
            let q = quat_exp([0.3 * s.sin(), 0.2, 0.5 * s]);
            t.t.push(s);
            t.rows.push(q.to_vec());
        }
        t
    }

    /// `table` with every attitude right-multiplied by `d` (a body-frame rotation) and,
    /// on odd rows, the sign of `q` flipped.
    fn rotated(table: &Table, d: Quat) -> Table {
        let mut out = table.clone();
        for (k, row) in out.rows.iter_mut().enumerate() {
            let q = quat_mul([row[0], row[1], row[2], row[3]], d);
            let s = if k % 2 == 1 { -1.0 } else { 1.0 };
            row.copy_from_slice(&q.map(|v| s * v));
        }
        out
    }

    #[test]
    fn a_reference_against_itself_and_against_known_rotations() {
        let r = reference();
        let all = Window::new(None, None).expect("window");
        let deg = 3f64.to_radians();
        // (body rotation, expected roll, pitch, yaw, angle [°]).
        let cases: &[(V3, [f64; 4])] = &[
            ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]),
            ([deg, 0.0, 0.0], [3.0, 0.0, 0.0, 3.0]),
            ([0.0, deg, 0.0], [0.0, 3.0, 0.0, 3.0]),
            ([0.0, 0.0, -deg], [0.0, 0.0, -3.0, 3.0]),
        ];
        for (axis, want) in cases {
            let est = rotated(&r, quat_exp(*axis));
            let c = compare(&est, &r, &all).expect("compares");
            assert_eq!(c.attitude.len(), 1001);
            let s = c.attitude_stats();
            for i in 0..4 {
                assert!((s[i].rms - want[i].abs()).abs() < 1e-9, "{axis:?}: {s:?}");
                assert!((s[i].max - want[i].abs()).abs() < 1e-9, "{axis:?}: {s:?}");
            }
            for (_, e) in &c.attitude {
                assert!((e[0] - want[0]).abs() < 1e-9 && (e[2] - want[2]).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn slerp_interpolates_between_samples_and_the_window_selects_times() {
        // The estimate at times between the reference's: slerp of a rotation at constant
        // rate is exact, so a copy of the motion sampled elsewhere compares to 0.
        let r = reference();
        let mut est = Table::new(r.columns.clone());
        for k in 0..300 {
            let s = 0.005 + f64::from(k) * 0.0333;
            est.t.push(s);
            est.rows.push(quat_exp([0.0, 0.0, 0.5 * s]).to_vec());
        }
        let mut spin = r.clone();
        for (t, row) in spin.t.iter().zip(spin.rows.iter_mut()) {
            row.copy_from_slice(&quat_exp([0.0, 0.0, 0.5 * t]));
        }
        let w = Window::new(Some(2.0), Some(8.0)).expect("window");
        let c = compare(&est, &spin, &w).expect("compares");
        assert!(c.attitude.iter().all(|(t, _)| (2.0..=8.0).contains(t)));
        assert_eq!(c.attitude.len(), c.in_window);
        assert!(c.attitude_stats()[3].max < 1e-9, "{:?}", c.attitude_stats());
        // No estimate time within the reference: an error, not an empty table.
        let late = Window::new(Some(20.0), None).expect("window");
        assert!(compare(&est, &spin, &late).is_err());
        assert!(Window::new(Some(5.0), Some(1.0)).is_err());
        assert!(Window::new(Some(f64::NAN), None).is_err());
    }

    #[test]
    fn positions_are_compared_where_both_have_them() {
        let mut cols: Vec<String> = (0..4).map(|i| format!("q_{i}")).collect();
        cols.extend((0..3).map(|i| format!("r_{i}")));
        let mut est = Table::new(cols.clone());
        let mut reference = Table::new(cols);
        for k in 0..=10 {
            let t = f64::from(k) * 0.1;
            est.t.push(t);
            est.rows.push(vec![1.0, 0.0, 0.0, 0.0, t + 3.0, -4.0, 0.0]);
            let r_0 = if k == 5 { f64::NAN } else { t };
            reference.t.push(t);
            reference.rows.push(vec![1.0, 0.0, 0.0, 0.0, r_0, 0.0, 0.0]);
        }
        let c = compare(&est, &reference, &Window::new(None, None).expect("w")).expect("ok");
        assert_eq!(c.position.len(), 10, "the NaN row is skipped");
        let s = c.position_stats();
        assert!((s[0].rms - 3.0).abs() < 1e-12 && (s[1].max - 4.0).abs() < 1e-12);
        assert!((s[3].rms - 5.0).abs() < 1e-12, "{s:?}");
        let missing = Table::new(vec!["r_0".into()]);
        assert!(compare(&missing, &reference, &Window::new(None, None).expect("w")).is_err());
    }
}
