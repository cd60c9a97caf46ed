//! PNG figures of a run, like the report's but readable: the attitude (against a truth,
//! its error in degrees — roll, pitch, yaw — with the ±3σ envelope from P; otherwise the
//! estimated roll, pitch and yaw), body rates and gyro drifts (biases) in °/s (against a
//! truth, the error with ±3σ), variances (log10 of the diagonal of P), and for
//! calibration filters the gyro gains and misalignments (`s_g`) and the accelerometer
//! misalignments (`l_a`), the estimate against the truth; for a watched run, the
//! consistency figure (NEES and NIS against their bands). The error curves are computed
//! in [`crate::plot_error`]. Drawn with `plotters`' bitmap backend
//! into an RGB buffer, written with the `png` encoder (plotters' own encoder would pull in
//! the whole `image` crate, JPEG decoding included, for this one format); text with
//! `ab_glyph` and the DejaVu Sans font of the `dejavu` crate (no system fonts).

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::consistency::Consistency;
use crate::log::Table;
use crate::text::excerpt;

/// At most this many points per curve (rows are decimated evenly).
const MAX_POINTS: usize = 2000;

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        // The font is compiled in; registration only fails on a corrupt font file.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// One figure: a title and the columns of its panels (one panel per column).
struct Figure {
    file: &'static str,
    title: &'static str,
    columns: Vec<String>,
    /// Plot `log10` of the values (variances).
    log10: bool,
    /// Drawn as errors against the truth ([`crate::plot_error`]) instead of overlaid.
    errors: Option<Errors>,
}

/// The figures drawn from errors: the attitude, or a block in °/s.
#[derive(Clone, Copy)]
enum Errors {
    Attitude,
    DegreesPerSecond(&'static str),
}

/// The panels of an error figure: against the truth when given, otherwise the estimate
/// (roll, pitch, yaw; a block in °/s); with the run's consistency, the attitude's ±3σ.
fn error_panels(
    kind: Errors,
    est: &Table,
    truth: Option<&Table>,
    checks: Option<&Consistency>,
) -> Option<Vec<Panel>> {
    use crate::plot_error::{attitude_angles, attitude_errors, block_errors};
    let series = match (kind, truth) {
        (Errors::Attitude, Some(t)) => attitude_errors(est, t, checks),
        (Errors::Attitude, None) => attitude_angles(est),
        (Errors::DegreesPerSecond(b), Some(t)) => {
            block_errors(est, t, (b, 3), 1f64.to_degrees(), "°/s")
        }
        (Errors::DegreesPerSecond(_), None) => None,
    }?;
    Some(series.iter().map(|s| s.panel()).collect())
}

fn names(block: &str, idx: impl IntoIterator<Item = usize>) -> Vec<String> {
    idx.into_iter().map(|i| format!("{block}_{i}")).collect()
}

/// The figures that `est` has columns for.
fn figures(est: &Table) -> Vec<Figure> {
    let has = |c: &str| est.column(c).is_some();
    let mut out = vec![
        Figure {
            file: "attitude.png",
            title: "attitude [°]: the error from the truth (roll, pitch, yaw) when given",
            columns: names("q", 0..4),
            log10: false,
            errors: Some(Errors::Attitude),
        },
        Figure {
            file: "rates.png",
            title: "body rates w: the error [°/s] when a truth is given, else [rad/s]",
            columns: names("w", 0..3),
            log10: false,
            errors: Some(Errors::DegreesPerSecond("w")),
        },
        Figure {
            file: "gyro_drifts.png",
            title: "gyro drifts b_g: the error [°/s] when a truth is given, else [rad/s]",
            columns: names("b_g", 0..3),
            log10: false,
            errors: Some(Errors::DegreesPerSecond("b_g")),
        },
    ];
    // An error-state filter's attitude variances are δθ's (rad², `var_dtheta_q_*`).
    let mut var: Vec<String> = [
        "q_1",
        "q_2",
        "q_3",
        "dtheta_q_0",
        "dtheta_q_1",
        "dtheta_q_2",
        "b_g_0",
        "b_g_1",
        "b_g_2",
    ]
    .iter()
    .map(|c| format!("var_{c}"))
    .collect();
    if has("s_g_0") {
        out.push(Figure {
            file: "gyro_gains.png",
            title: "gyro gains s_g diagonal",
            columns: names("s_g", [0, 4, 8]),
            log10: false,
            errors: None,
        });
        out.push(Figure {
            file: "gyro_misalignments.png",
            title: "gyro misalignments s_g off-diagonal",
            columns: names("s_g", [1, 2, 3, 5, 6, 7]),
            log10: false,
            errors: None,
        });
        var.extend(["var_s_g_0".into(), "var_s_g_1".into()]);
    }
    if has("l_a_0") {
        out.push(Figure {
            file: "accel_misalignments.png",
            title: "accelerometer misalignments l_a",
            columns: names("l_a", 0..6),
            log10: false,
            errors: None,
        });
        var.push("var_l_a_0".into());
    }
    out.push(Figure {
        file: "variances.png",
        title: if has("var_dtheta_q_0") {
            "log10 of the variances (diagonal of P; var_dtheta_q: the error-state attitude's δθ, rad²)"
        } else {
            "log10 of the variances (diagonal of P)"
        },
        columns: var,
        log10: true,
        errors: None,
    });
    out.into_iter()
        .map(|mut f| {
            f.columns.retain(|c| has(c));
            f
        })
        .filter(|f| !f.columns.is_empty())
        .collect()
}

/// `(t, value)` of column `c`, decimated, finite values only (`log10` if asked).
fn series(t: &Table, c: &str, log10: bool) -> Vec<(f64, f64)> {
    let Some(i) = t.column(c) else {
        return Vec::new();
    };
    let step = t.rows.len().div_ceil(MAX_POINTS).max(1);
    t.t.iter()
        .zip(&t.rows)
        .step_by(step)
        .filter_map(|(&time, row)| {
            let v = *row.get(i)?;
            let v = if log10 { v.log10() } else { v };
            (v.is_finite() && time.is_finite()).then_some((time, v))
        })
        .collect()
}

/// The smallest width of an axis relative to its values' magnitude: a narrower range
/// has ticks that do not advance in `f64` (the axis code then never ends).
const MIN_RELATIVE_WIDTH: f64 = 1e-9;

/// An axis range over `values` (finite ones), padded by `pad` of its width on each side:
/// computed from the half-width so that it cannot overflow, clamped to finite bounds, and
/// at least [`MIN_RELATIVE_WIDTH`] of the magnitude (and 1e-9) wide. `None` without a
/// finite value.
pub fn axis_range(values: impl Iterator<Item = f64>, pad: f64) -> Option<std::ops::Range<f64>> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold(None, |acc: Option<(f64, f64)>, v| {
            Some(acc.map_or((v, v), |(lo, hi)| (lo.min(v), hi.max(v))))
        })?;
    // Centre and half-width within ±f64::MAX/4 (values beyond are clipped), so that the
    // ends and the width, which the axis code divides by, stay finite.
    let quarter = f64::MAX / 4.0;
    let mid = (lo / 2.0 + hi / 2.0).clamp(-quarter, quarter);
    let half = ((hi / 2.0 - lo / 2.0) * (1.0 + 2.0 * pad))
        .min(quarter)
        .max(mid.abs() * MIN_RELATIVE_WIDTH)
        .max(1e-9);
    Some(mid - half..mid + half)
}

/// The points moved into the axis ranges (values beyond ±f64::MAX/4 drawn at the edge:
/// the bitmap coordinates of a point far outside overflow).
fn clip(
    points: Vec<(f64, f64)>,
    x: &std::ops::Range<f64>,
    y: &std::ops::Range<f64>,
) -> Vec<(f64, f64)> {
    points
        .into_iter()
        .map(|(t, v)| (t.clamp(x.start, x.end), v.clamp(y.start, y.end)))
        .collect()
}

fn draw(
    fig: &Figure,
    (est, truth): (&Table, Option<&Table>),
    checks: Option<&Consistency>,
    file: &Path,
) -> Result<(), String> {
    if let Some(panels) = fig.errors.and_then(|k| error_panels(k, est, truth, checks)) {
        return write_panels(file, fig.title, &panels);
    }
    let panels: Vec<Panel> = fig
        .columns
        .iter()
        .map(|c| {
            let tr = if fig.log10 {
                Vec::new()
            } else {
                truth.map(|t| series(t, c, false)).unwrap_or_default()
            };
            Panel {
                caption: c.clone(),
                // The truth first, so that the estimate is drawn over it.
                curves: vec![(tr, RED), (series(est, c, fig.log10), BLUE)],
            }
        })
        .collect();
    write_panels(file, fig.title, &panels)
}

/// One panel of a figure: its caption and curves (points, colour), drawn in order.
pub struct Panel {
    pub caption: String,
    pub curves: Vec<(Vec<(f64, f64)>, RGBColor)>,
}

/// Draws `panels` one above the other under `title` and writes them as a PNG (not
/// atomically: [`plot_run`] and callers write through [`crate::atomic::replace`]).
pub fn write_panels(file: &Path, title: &str, panels: &[Panel]) -> Result<(), String> {
    register_font();
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", file.display());
    let n = panels.len().max(1);
    let (width, height) = (1000u32, (180 * n + 60) as u32);
    let mut rgb = vec![0u8; 3 * width as usize * height as usize];
    render(title, panels, &mut rgb, (width, height)).map_err(|e| err(&e))?;
    write_png(file, &rgb, (width, height)).map_err(|e| err(&e))
}

/// Writes an 8-bit RGB image as a PNG file.
fn write_png(file: &Path, rgb: &[u8], (width, height): (u32, u32)) -> Result<(), String> {
    let out = std::io::BufWriter::new(std::fs::File::create(file).map_err(|e| e.to_string())?);
    let mut encoder = png::Encoder::new(out, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(|e| e.to_string())?;
    writer.write_image_data(rgb).map_err(|e| e.to_string())?;
    writer.finish().map_err(|e| e.to_string())
}

/// Draws the panels into an RGB buffer of the given size.
fn render(title: &str, panels: &[Panel], rgb: &mut [u8], size: (u32, u32)) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| e.to_string();
    let root = BitMapBackend::with_buffer(rgb, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let root = root
        .titled(title, ("sans-serif", 22))
        .map_err(|e| err(&e))?;
    for (area, panel) in root
        .split_evenly((panels.len().max(1), 1))
        .iter()
        .zip(panels)
    {
        let all = || panel.curves.iter().flat_map(|c| c.0.iter());
        let (Some(x_range), Some(y_range)) = (
            axis_range(all().map(|p| p.0), 0.0),
            axis_range(all().map(|p| p.1), 0.05),
        ) else {
            continue;
        };
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(28)
            .y_label_area_size(70)
            .caption(&panel.caption, ("sans-serif", 16))
            .build_cartesian_2d(x_range.clone(), y_range.clone())
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("t [s]")
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(|e| err(&e))?;
        for (points, colour) in &panel.curves {
            if points.is_empty() {
                continue;
            }
            let points = clip(points.clone(), &x_range, &y_range);
            chart
                .draw_series(LineSeries::new(points, colour.stroke_width(1)))
                .map_err(|e| err(&e))?;
        }
    }
    root.present().map_err(|e| err(&e))
}

/// The files [`plot_run`] writes for `est` into `dir`.
pub fn figure_files(est: &Table, dir: &Path) -> Vec<PathBuf> {
    figures(est).iter().map(|f| dir.join(f.file)).collect()
}

/// The columns the figures plot, for a message.
fn plotted_columns() -> String {
    "q_0…q_3, w_0…w_2, b_g_0…b_g_2, var_q_1…, var_dtheta_q_0…, s_g_0…s_g_8, l_a_0…l_a_5".to_owned()
}

/// Whether `est` has a column some figure plots; if not, the error lists its columns.
pub fn plottable(est: &Table) -> Result<(), String> {
    if !figures(est).is_empty() {
        return Ok(());
    }
    let mut have: Vec<String> = est.columns.iter().take(20).map(|c| excerpt(c)).collect();
    if est.columns.len() > 20 {
        have.push(format!("… ({} columns)", est.columns.len()));
    }
    Err(format!(
        "nothing to plot: expected some of the columns {}; the file has {}",
        plotted_columns(),
        if have.is_empty() {
            "only `t`".to_owned()
        } else {
            format!("`t`, {}", have.join(", "))
        }
    ))
}

/// Writes the figures of `est` (against `truth` if given) into `dir`; their paths. Each
/// figure is written whole or not at all ([`crate::atomic::replace`]). An estimate with
/// no column any figure plots is an error ([`plottable`]).
pub fn plot_run(est: &Table, truth: Option<&Table>, dir: &Path) -> Result<Vec<PathBuf>, String> {
    plot_run_checked(est, truth, None, dir)
}

/// [`plot_run`] for a run watched by a [`crate::consistency::Recorder`] (`checks`): the
/// attitude error's ±3σ envelope, and `consistency.png` (NEES and NIS against their
/// bands).
pub fn plot_run_checked(
    est: &Table,
    truth: Option<&Table>,
    checks: Option<&Consistency>,
    dir: &Path,
) -> Result<Vec<PathBuf>, String> {
    register_font();
    plottable(est)?;
    let figs = figures(est);
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let mut written = Vec::new();
    for fig in figs {
        let file = dir.join(fig.file);
        crate::atomic::replace(&file, |tmp, _| draw(&fig, (est, truth), checks, tmp))?;
        written.push(file);
    }
    let panels = checks.map(crate::plot_error::consistency_panels);
    if let Some(panels) = panels.filter(|p| !p.is_empty()) {
        let file = dir.join("consistency.png");
        let title = "consistency: NEES and NIS (blue) against their 95 % chi-square bands (red)";
        crate::atomic::replace(&file, |tmp, _| write_panels(tmp, title, &panels))?;
        written.push(file);
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiments::{demo, run_builtin_checked};
    use crate::sim::parse_profile;

    #[test]
    fn axis_ranges_are_finite_and_wide_enough_for_any_values() {
        let cases: &[&[f64]] = &[
            &[-1.7e308, 1.7e308],
            &[f64::MAX, f64::MAX],
            &[1e300, 1e300],
            &[0.0, 0.0],
            &[f64::MIN_POSITIVE, 5e-324],
            &[f64::NAN, 1.0, f64::INFINITY],
            &[-3.0, 2.0],
        ];
        for vals in cases {
            let r = axis_range(vals.iter().copied(), 0.05).expect("a range");
            assert!(r.start.is_finite() && r.end.is_finite(), "{vals:?}: {r:?}");
            let width = r.end - r.start;
            assert!(width > 0.0, "{vals:?}: {r:?}");
            // Ticks at a tenth of the width advance: start + width/10 > start.
            assert!(r.start + width / 10.0 > r.start, "{vals:?}: {r:?}");
            assert!(width.is_finite(), "{vals:?}: {r:?}");
        }
        assert!(axis_range([f64::NAN].into_iter(), 0.0).is_none());
        assert_eq!(axis_range([-3.0, 2.0].into_iter(), 0.0), Some(-3.0..2.0));
    }

    #[test]
    fn an_estimate_without_plotted_columns_is_an_error_listing_its_columns() {
        let t = Table::new(vec!["speed".into(), "depth".into()]);
        // Values far beyond the clipped axis range are drawn at its edge, not overflowed.
        let mut extreme = Table::new(vec!["q_0".into(), "w_1".into()]);
        extreme.t.extend([f64::NAN, 1e-300, 1.0]);
        extreme.rows.extend([
            vec![-1e308, 1e300],
            vec![-1e308, -1e308],
            vec![f64::MAX, 0.0],
        ]);
        let out = std::env::temp_dir().join(format!("runtime_plot_far_{}", std::process::id()));
        assert_eq!(plot_run(&extreme, None, &out).expect("plots").len(), 2);
        let _ = std::fs::remove_dir_all(&out);
        let dir = std::env::temp_dir().join(format!("runtime_plot_none_{}", std::process::id()));
        let e = plot_run(&t, None, &dir).expect_err("nothing to plot");
        assert!(
            e.contains("nothing to plot") && e.contains("speed, depth"),
            "{e}"
        );
        assert!(!dir.exists(), "nothing created");
    }

    #[test]
    fn a_run_gives_its_figures_as_pngs() {
        let mut s = demo(1);
        s.profile = parse_profile("rest:2+box:1", 1).expect("profile");
        let (o, checks) = run_builtin_checked(&s).expect("runs");
        let dir = std::env::temp_dir().join(format!("runtime_plot_{}", std::process::id()));
        let (est, truth) = (&o.result.estimates, Some(&o.sim.truth));
        let files = plot_run_checked(est, truth, Some(&checks), &dir).expect("plots");
        let names: Vec<String> = files
            .iter()
            .filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned()))
            .collect();
        assert_eq!(
            names,
            [
                "attitude.png",
                "rates.png",
                "gyro_drifts.png",
                "variances.png",
                "consistency.png"
            ]
        );
        for f in &files {
            let bytes = std::fs::read(f).expect("read");
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", f.display());
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
