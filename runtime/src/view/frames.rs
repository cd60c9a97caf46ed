//! The data the replay page embeds: the attitude quaternion found in a table
//! ([`find_quaternion`]: the block `q`, else another block of four columns whose rows are
//! unit quaternions), the estimate's rows decimated to at most [`MAX_FRAMES`] (first and
//! last kept, [`pick`]), the truth resampled onto those times (normalised linear
//! interpolation, `None` outside the truth's span), quaternion signs made continuous
//! (and the truth's aligned with the estimate's), and the attitude's standard deviations
//! ([`Spread`]): of the quaternion components from the `var_<block>_<i>` columns (an
//! additive filter), or of the rotation error δθ from the `var_dtheta_<block>_<l>` columns
//! (an error-state filter, `error_state = true;`, whose `q_0` has no variance).
//! [`Frames::to_json`] prints it all as the page's JSON.

use std::fmt::Write as _;

use crate::log::Table;
use crate::math::Quat;
use crate::text::{excerpt, num};

/// The most frames a page embeds (a 19-state hour-long run has 90,001 rows; a browser
/// replays a few thousand frames smoothly and the page stays under half a megabyte).
pub const MAX_FRAMES: usize = 3000;

/// How far (relative) a row's norm may be from 1 for a block other than `q` to count as
/// a quaternion.
const UNIT_TOLERANCE: f64 = 0.01;

/// Where a table keeps its attitude.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct QuatColumns {
    /// The block name (`q` for every shipped spec).
    pub block: String,
    /// The indices of `<block>_0` … `<block>_3`.
    pub cols: [usize; 4],
    /// The attitude's variance columns, when the table has them.
    pub var: Option<Spread>,
}

/// The variance columns of a table's attitude.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Spread {
    /// `var_<block>_0` … `var_<block>_3`: the quaternion components' (an additive filter).
    Quaternion([usize; 4]),
    /// `var_dtheta_<block>_0` … `_2`: the rotation error δθ's about the body axes, rad² (an
    /// error-state filter).
    Rotation([usize; 3]),
}

impl Spread {
    /// The variance columns of `block` in `t`: the quaternion's four, else δθ's three.
    fn find(t: &Table, block: &str) -> Option<Spread> {
        if let Some(c) = four_columns(t, "var_", block) {
            return Some(Spread::Quaternion(c));
        }
        let col = |l: usize| t.column(&format!("var_dtheta_{block}_{l}"));
        Some(Spread::Rotation([col(0)?, col(1)?, col(2)?]))
    }

    fn columns(&self) -> &[usize] {
        match self {
            Spread::Quaternion(c) => c,
            Spread::Rotation(c) => c,
        }
    }

    /// The page's name of the kind.
    fn kind(&self) -> &'static str {
        match self {
            Spread::Quaternion(_) => "quaternion",
            Spread::Rotation(_) => "rotation",
        }
    }
}

/// The indices of `<block>_0..<block>_3` in `t`, when all four exist and `<block>_4`
/// does not (a block of exactly four elements).
fn four_columns(t: &Table, prefix: &str, block: &str) -> Option<[usize; 4]> {
    let col = |i: usize| t.column(&format!("{prefix}{block}_{i}"));
    if col(4).is_some() {
        return None;
    }
    Some([col(0)?, col(1)?, col(2)?, col(3)?])
}

fn norm(q: Quat) -> f64 {
    q.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn row_quat(row: &[f64], cols: [usize; 4]) -> Quat {
    cols.map(|c| row.get(c).copied().unwrap_or(f64::NAN))
}

/// Whether every row of `cols` in `t` is a unit quaternion (within [`UNIT_TOLERANCE`]).
fn all_unit(t: &Table, cols: [usize; 4]) -> bool {
    !t.rows.is_empty()
        && t.rows
            .iter()
            .all(|r| (norm(row_quat(r, cols)) - 1.0).abs() <= UNIT_TOLERANCE)
}

/// The block names of `t` (a column `<block>_<digits>` gives `<block>`), first-seen
/// order, without `var_` columns.
fn blocks(t: &Table) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for c in t.columns.iter().filter(|c| !c.starts_with("var_")) {
        if let Some((b, i)) = c.rsplit_once('_') {
            if i.bytes().all(|d| d.is_ascii_digit()) && !out.iter().any(|o| o == b) {
                out.push(b.to_owned());
            }
        }
    }
    out
}

/// The attitude block of `t`: `q` when it has `q_0..q_3`, else the first block of
/// exactly four elements whose every row is a unit quaternion. The error names what was
/// looked for and lists the table's columns.
pub fn find_quaternion(t: &Table) -> Result<QuatColumns, String> {
    let found = four_columns(t, "", "q")
        .map(|c| ("q".to_owned(), c))
        .or_else(|| {
            blocks(t).into_iter().find_map(|b| {
                let c = four_columns(t, "", &b).filter(|&c| all_unit(t, c))?;
                Some((b, c))
            })
        });
    match found {
        Some((block, cols)) => Ok(QuatColumns {
            var: Spread::find(t, &block),
            block,
            cols,
        }),
        None => Err(format!(
            "no attitude quaternion: expected the columns q_0, q_1, q_2, q_3 (or another \
             block of four whose rows are unit quaternions); the file has {}",
            column_list(t)
        )),
    }
}

/// The columns of `t` for a message (at most 20, each bounded).
fn column_list(t: &Table) -> String {
    let mut have: Vec<String> = t.columns.iter().take(20).map(|c| excerpt(c)).collect();
    if t.columns.len() > 20 {
        have.push(format!("… ({} columns)", t.columns.len()));
    }
    if have.is_empty() {
        "only `t`".to_owned()
    } else {
        format!("`t`, {}", have.join(", "))
    }
}

/// The rows to keep of `n` so that at most `max` remain (`max ≥ 2`): all of them when
/// `n ≤ max`, else `max` rows evenly spread, the first and the last included.
pub fn pick(n: usize, max: usize) -> Vec<usize> {
    let max = max.max(2);
    if n <= max {
        return (0..n).collect();
    }
    // k (n−1) / (max−1) rounded: strictly increasing since n − 1 > max − 1.
    (0..max)
        .map(|k| ((k * (n - 1)) as f64 / (max - 1) as f64).round() as usize)
        .collect()
}

/// `q` normalised, its sign chosen so that its scalar product with `near` is ≥ 0.
fn align(q: Quat, near: Quat) -> Quat {
    let n = norm(q);
    let dot: f64 = q.iter().zip(near).map(|(a, b)| a * b).sum();
    let s = if dot < 0.0 { -1.0 / n } else { 1.0 / n };
    q.map(|x| x * s)
}

/// The quaternion of row `k` of `t`, or an error naming the row's time when it is not a
/// finite non-zero quaternion.
fn quat_at_row(t: &Table, cols: [usize; 4], k: usize, what: &str) -> Result<Quat, String> {
    let q = row_quat(&t.rows[k], cols);
    let n = norm(q);
    if n.is_finite() && n > 1e-9 {
        Ok(q)
    } else {
        Err(format!(
            "{what}: data row {} (t = {} s) has no attitude: [{}] is not a finite non-zero \
             quaternion",
            k + 1,
            num(t.t[k]),
            q.map(num).join(", ")
        ))
    }
}

/// Refuses a table with no rows, or whose times are not finite or go backwards (the
/// replay seeks by time).
fn check_times(t: &Table, what: &str) -> Result<(), String> {
    if t.t.is_empty() {
        return Err(format!("{what}: no rows (only a header)"));
    }
    if let Some(k) = t.t.iter().position(|x| !x.is_finite()) {
        return Err(format!(
            "{what}: data row {} has a time of {}: expected a finite number of seconds",
            k + 1,
            num(t.t[k])
        ));
    }
    for (k, w) in t.t.windows(2).enumerate() {
        if w[1] < w[0] {
            return Err(format!(
                "{what}: data row {} (t = {} s) goes back in time from {} s",
                k + 2,
                num(w[1]),
                num(w[0])
            ));
        }
    }
    Ok(())
}

/// The truth's attitude, resampled at the estimate's frame times.
struct Truth<'a> {
    table: &'a Table,
    cols: [usize; 4],
    /// For errors.
    name: &'a str,
}

impl Truth<'_> {
    /// The normalised interpolation at `time`, aligned with `near`; `None` outside the
    /// truth's span (beyond a micro-second either end).
    fn at(&self, time: f64, near: Quat) -> Result<Option<Quat>, String> {
        let ts = &self.table.t;
        let (first, last) = (ts[0], ts[ts.len() - 1]);
        if time < first - 1e-6 || time > last + 1e-6 {
            return Ok(None);
        }
        let k = ts.partition_point(|&x| x < time).min(ts.len() - 1);
        let b = quat_at_row(self.table, self.cols, k, self.name)?;
        if k == 0 || ts[k] <= ts[k - 1] || ts[k] <= time {
            return Ok(Some(align(b, near)));
        }
        let a = quat_at_row(self.table, self.cols, k - 1, self.name)?;
        let b = align(b, a);
        let w = (time - ts[k - 1]) / (ts[k] - ts[k - 1]);
        let q: Quat = std::array::from_fn(|i| a[i] + (b[i] - a[i]) * w);
        Ok(Some(align(q, near)))
    }
}

/// What the page replays.
#[derive(Clone, Debug, PartialEq)]
pub struct Frames {
    /// The estimate's attitude block.
    pub block: String,
    /// Rows of the estimate file.
    pub rows: usize,
    pub t: Vec<f64>,
    /// Unit quaternions, consecutive ones with a non-negative scalar product.
    pub q: Vec<Quat>,
    /// The truth at each frame (`None`: outside its span); `None` without a truth.
    pub truth: Option<Vec<Option<Quat>>>,
    /// The square roots of the attitude's variance columns at each frame (four or three
    /// a frame, NaN where a variance is negative); `None` without the variance columns.
    pub sd: Option<Vec<Vec<f64>>>,
    /// Where `sd` comes from, and the names of its columns.
    pub spread: Option<(Spread, Vec<String>)>,
}

impl Frames {
    /// The frames of `est` (and `truth`), at most `max` of them; each table comes with
    /// the name its errors start with (its file).
    pub fn new(
        (est, est_name): (&Table, &str),
        truth: Option<(&Table, &str)>,
        max: usize,
    ) -> Result<Frames, String> {
        check_times(est, est_name)?;
        let qc = find_quaternion(est).map_err(|e| format!("{est_name}: {e}"))?;
        let truth = match truth {
            Some((t, name)) => {
                check_times(t, name)?;
                let c = find_quaternion(t).map_err(|e| format!("{name}: {e}"))?;
                Some(Truth {
                    table: t,
                    cols: c.cols,
                    name,
                })
            }
            None => None,
        };
        let keep = pick(est.t.len(), max);
        let mut f = Frames {
            block: qc.block.clone(),
            rows: est.t.len(),
            t: Vec::with_capacity(keep.len()),
            q: Vec::with_capacity(keep.len()),
            truth: truth.as_ref().map(|_| Vec::with_capacity(keep.len())),
            sd: qc.var.map(|_| Vec::with_capacity(keep.len())),
            spread: qc.var.map(|v| {
                let names = v.columns().iter().map(|&c| est.columns[c].clone());
                (v, names.collect())
            }),
        };
        let mut prev = [1.0, 0.0, 0.0, 0.0];
        for k in keep {
            let q = align(quat_at_row(est, qc.cols, k, est_name)?, prev);
            prev = q;
            f.t.push(est.t[k]);
            f.q.push(q);
            if let (Some(tr), Some(out)) = (&truth, f.truth.as_mut()) {
                out.push(tr.at(est.t[k], q)?);
            }
            if let (Some(var), Some(out)) = (qc.var, f.sd.as_mut()) {
                let row = &est.rows[k];
                let value = |&c: &usize| row.get(c).copied().unwrap_or(f64::NAN).sqrt();
                out.push(var.columns().iter().map(value).collect());
            }
        }
        Ok(f)
    }

    /// The page's JSON: `block`, `rows`, `frames`, `t`, flat `q` (four numbers a frame),
    /// `truth` (flat, `null`s where missing, or `null`), `sd` (flat, as many numbers a
    /// frame as `sdColumns` has, or `null`), `sdColumns` (the variance columns the σ come
    /// from) and `sdKind` (`"quaternion"`: σ of the components; `"rotation"`: σ of δθ in
    /// radians, an error-state filter), plus `estimate` and
    /// `truthFile` (names for the page's title). Strings are escaped so that the text
    /// can sit in a `<script>` element.
    pub fn to_json(&self, estimate: &str, truth_file: Option<&str>) -> String {
        let mut s = String::with_capacity(64 * self.t.len() + 256);
        let _ = write!(
            s,
            "{{\"estimate\":{},\"truthFile\":{},\"block\":{},\"rows\":{},\"frames\":{},\"t\":[",
            json_str(estimate),
            truth_file.map_or_else(|| "null".to_owned(), json_str),
            json_str(&self.block),
            self.rows,
            self.t.len()
        );
        join(&mut s, self.t.iter(), |s, &t| number(s, t, 6));
        s.push_str("],\"q\":");
        quats(&mut s, self.q.iter().map(Some), 7);
        s.push_str(",\"truth\":");
        match &self.truth {
            Some(tr) => quats(&mut s, tr.iter().map(Option::as_ref), 7),
            None => s.push_str("null"),
        }
        s.push_str(",\"sd\":");
        match &self.sd {
            Some(sd) => {
                s.push('[');
                join(&mut s, sd.iter().flatten(), |s, &x| sci(s, x));
                s.push(']');
            }
            None => s.push_str("null"),
        }
        let (columns, kind) = match &self.spread {
            Some((spread, names)) => {
                let names: Vec<String> = names.iter().map(|n| json_str(n)).collect();
                (format!("[{}]", names.join(",")), json_str(spread.kind()))
            }
            None => ("null".to_owned(), "null".to_owned()),
        };
        let _ = write!(s, ",\"sdColumns\":{columns},\"sdKind\":{kind}}}");
        s
    }
}

/// `items` written by `one`, comma-separated.
fn join<T>(s: &mut String, items: impl Iterator<Item = T>, one: impl Fn(&mut String, T)) {
    for (i, x) in items.enumerate() {
        if i > 0 {
            s.push(',');
        }
        one(s, x);
    }
}

/// Quaternions as a flat array, four `null`s for a missing one.
fn quats<'a>(s: &mut String, qs: impl Iterator<Item = Option<&'a Quat>>, decimals: usize) {
    s.push('[');
    join(s, qs, |s, q| match q {
        Some(q) => join(s, q.iter(), |s, &x| number(s, x, decimals)),
        None => s.push_str("null,null,null,null"),
    });
    s.push(']');
}

/// A JSON number with at most `decimals` decimals (trailing zeros dropped); `null` when
/// not finite.
fn number(s: &mut String, x: f64, decimals: usize) {
    if !x.is_finite() {
        s.push_str("null");
        return;
    }
    let text = format!("{x:.decimals$}");
    let text = if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.')
    } else {
        &text
    };
    s.push_str(if text == "-0" { "0" } else { text });
}

/// A JSON number to four significant digits (`1.234e-3`); `null` when not finite.
fn sci(s: &mut String, x: f64) {
    if x.is_finite() {
        let _ = write!(s, "{x:.3e}");
    } else {
        s.push_str("null");
    }
}

/// A JSON string; `<`, `>` and `&` escaped too, so it may sit inside `<script>`.
pub fn json_str(text: &str) -> String {
    let mut s = String::with_capacity(text.len() + 2);
    s.push('"');
    for c in text.chars() {
        match c {
            '"' => s.push_str("\\\""),
            '\\' => s.push_str("\\\\"),
            '<' | '>' | '&' | '\u{2028}' | '\u{2029}' => {
                let _ = write!(s, "\\u{:04x}", c as u32);
            }
            c if (c as u32) < 0x20 => {
                let _ = write!(s, "\\u{:04x}", c as u32);
            }
            c => s.push(c),
        }
    }
    s.push('"');
    s
}
