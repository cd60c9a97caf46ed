//! `estc observe`'s printout: the whole trajectory's verdict, one line per window, and a
//! summary of how each coordinate's observability changes along the trajectory.

use std::fmt::Write as _;

use super::verdict::{verdict, Direction, Verdict};
use super::Analysis;

fn show(d: &Direction) -> String {
    let mut s = String::new();
    for (k, (c, n)) in d.iter().enumerate() {
        let sign = if *c < 0.0 { "−" } else { "+" };
        if k == 0 {
            let _ = write!(s, "{}{:.2} {n}", if *c < 0.0 { "−" } else { "" }, c.abs());
        } else {
            let _ = write!(s, " {sign} {:.2} {n}", c.abs());
        }
    }
    s
}

/// The verdict's unobservable part in words: "b_g_2; 0.71 r_0 − 0.71 v_0".
fn hidden(v: &Verdict) -> String {
    let mut parts = v.unobservable.clone();
    parts.extend(v.mixed.iter().map(|d| format!("({})", show(d))));
    if parts.is_empty() {
        "—".into()
    } else {
        parts.join(", ")
    }
}

fn weak(v: &Verdict) -> String {
    if v.weak.is_empty() {
        return "—".into();
    }
    let parts: Vec<String> = v
        .weak
        .iter()
        .map(|(s, d)| format!("σ {s:.3}: {}", show(d)))
        .collect();
    parts.join("; ")
}

/// The full printout of `a`.
pub fn render(a: &Analysis) -> String {
    let names = &a.coords;
    let weak_at = a.options.weak;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "observability of `{}`: {} coordinates ({})",
        a.spec,
        names.len(),
        names.join(", ")
    );
    for q in &a.quaternions {
        let _ = writeln!(
            out,
            "{q}: three rotation angles {q}_rot_n, {q}_rot_e, {q}_rot_d (about north, east, \
             down); its norm is a constraint (renormalised every step), projected out"
        );
    }
    let _ = writeln!(out, "rows: {}", a.rows.join(", "));
    for s in &a.silent {
        let _ = writeln!(
            out,
            "warning: no `{s}` sample in the log: its rows add nothing"
        );
    }
    let _ = writeln!(
        out,
        "σ: singular values of the observability Gramian, each coordinate scaled by its \
         prior σ (init_var); unobservable: σ ≤ {:.0e}·σ_max; weak: σ ≤ {weak_at}",
        super::verdict::RELATIVE_ZERO
    );
    let v = verdict(&a.whole, names, weak_at);
    let _ = writeln!(
        out,
        "\nwhole trajectory ({:.1}–{:.1} s, {} samples): rank {}/{}",
        a.whole.from, a.whole.to, a.whole.samples, v.rank, v.dimension
    );
    let _ = writeln!(out, "  unobservable: {}", hidden(&v));
    let _ = writeln!(out, "  weak: {}", weak(&v));
    let _ = writeln!(
        out,
        "\nwindows of {} s: t [s], rank, least known observable coordinate (marginal σ), unobservable | weak",
        a.options.window
    );
    let verdicts: Vec<Verdict> = a
        .windows
        .iter()
        .map(|w| verdict(w, names, weak_at))
        .collect();
    for (w, v) in a.windows.iter().zip(&verdicts) {
        let _ = writeln!(
            out,
            "  {:7.1}–{:<7.1} {:>2}/{} {}  {} | {}",
            w.from,
            w.to,
            v.rank,
            v.dimension,
            least_known(v, names),
            hidden(v),
            weak(v)
        );
    }
    out.push_str(&summary(a, &verdicts));
    out
}

/// The observable coordinate of least marginal σ: "q_rot_d 3.2".
fn least_known(v: &Verdict, names: &[String]) -> String {
    let least = v
        .marginal
        .iter()
        .zip(names)
        .filter(|(m, _)| **m > 0.0)
        .min_by(|a, b| a.0.total_cmp(b.0));
    match least {
        Some((m, n)) => format!("{n:>9} {m:9.3}"),
        None => format!("{:>19}", "—"),
    }
}

/// Per coordinate: in how many windows it is unobservable or weak, and the range of its
/// marginal σ over the windows (the smallest with its window's start).
fn summary(a: &Analysis, verdicts: &[Verdict]) -> String {
    let mut out = String::from(
        "\nalong the trajectory: per coordinate, marginal σ (whole trajectory; per window: \
         least at t, most), unobservable, weak\n",
    );
    let whole = verdict(&a.whole, &a.coords, a.options.weak);
    let n = verdicts.len();
    for (i, name) in a.coords.iter().enumerate() {
        let hidden = verdicts.iter().filter(|v| v.hides(name)).count();
        let weak = verdicts.iter().filter_map(|v| v.weak_sigma(name)).count();
        let (mut lo, mut at, mut hi) = (f64::INFINITY, 0.0, 0.0f64);
        for (w, v) in a.windows.iter().zip(verdicts) {
            let m = v.marginal[i];
            if m < lo {
                (lo, at) = (m, w.from);
            }
            hi = hi.max(m);
        }
        let all = whole.marginal[i];
        let _ = write!(
            out,
            "  {name:>9}  {all:9.3}  {lo:9.3} (t {at:6.1})  {hi:9.3}"
        );
        if hidden > 0 {
            let _ = write!(out, "  unobservable in {hidden}/{n} windows");
        }
        if weak > 0 {
            let _ = write!(out, "  weak in {weak}/{n} windows");
        }
        out.push('\n');
    }
    out
}
