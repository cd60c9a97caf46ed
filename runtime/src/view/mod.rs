//! `estc view`: one self-contained HTML page replaying the attitude history of an
//! estimate file on a 3-D airframe, the truth as a translucent ghost when given.
//!
//! The Rust side ([`frames`]) finds the attitude quaternion, decimates the rows to at most
//! [`MAX_FRAMES`] (first and last kept), resamples the truth onto the same times and
//! prints it all as JSON; [`page`] puts that JSON, the page's script (`view.js`, a
//! canvas-2D renderer of its own: painter's algorithm, flat shading) and its markup and
//! style (`view.html`) into one file that needs no network. The page honours a URL
//! fragment (`#t=12.5&paused`, `slider=K`, `speed=2`, `truth=0`, `shot`, `probe`: see
//! `view.js`) and mirrors what it draws in the `data-` attributes of `#status`, which is
//! how `scripts/view-check.sh` tests it in a headless browser.
//!
//! [`write_view`] reads the files and writes the page atomically ([`crate::atomic`]),
//! refusing an output that names an input; [`write_page`] writes one from tables already
//! in memory (`estc demo`, `estc experiments`).

pub mod frames;

use std::path::Path;

pub use frames::{find_quaternion, pick, Frames, QuatColumns, Spread, MAX_FRAMES};

use crate::atomic::{refuse_overwriting_inputs, write_bytes};
use crate::log::{read_table, Table};

/// The page's markup and style, with the markers `@TITLE@`, `@DATA@` and `@SCRIPT@`.
const TEMPLATE: &str = include_str!("view.html");
/// The page's script (the renderer and the controls).
const SCRIPT: &str = include_str!("view.js");

/// What a written page holds, for the command's report.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Summary {
    /// The estimate's attitude block.
    pub block: String,
    /// Rows of the estimate.
    pub rows: usize,
    /// Frames embedded (at most [`MAX_FRAMES`]).
    pub frames: usize,
    /// Whether the page has a truth ghost.
    pub truth: bool,
    /// Whether the page shows standard deviations (the estimate has `var_<block>_*`).
    pub sd: bool,
}

impl std::fmt::Display for Summary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} frames of {} rows (attitude `{}`{}{})",
            self.frames,
            self.rows,
            self.block,
            if self.truth { ", truth ghost" } else { "" },
            if self.sd {
                ", σ from the variances"
            } else {
                ", no variances"
            }
        )
    }
}

/// `text` escaped for HTML text and attribute values.
fn html_escape(text: &str) -> String {
    let mut s = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => s.push_str("&amp;"),
            '<' => s.push_str("&lt;"),
            '>' => s.push_str("&gt;"),
            '"' => s.push_str("&quot;"),
            c => s.push(c),
        }
    }
    s
}

/// `template` with each `(marker, value)` filled in, the markers found in order (a value
/// is never searched for a later marker).
fn fill(template: &str, parts: &[(&str, &str)]) -> String {
    let extra: usize = parts.iter().map(|(_, v)| v.len()).sum();
    let mut out = String::with_capacity(template.len() + extra);
    let mut rest = template;
    for (marker, value) in parts {
        // A missing marker fills nothing (the tests check the template has each once).
        if let Some((before, after)) = rest.split_once(marker) {
            out.push_str(before);
            out.push_str(value);
            rest = after;
        }
    }
    out.push_str(rest);
    out
}

/// The page for `frames`; `estimate` and `truth` name the files in its title.
pub fn page(frames: &Frames, estimate: &str, truth: Option<&str>) -> String {
    let title = match truth {
        Some(t) => format!("{estimate} (truth: {t}) — attitude replay"),
        None => format!("{estimate} — attitude replay"),
    };
    fill(
        TEMPLATE,
        &[
            ("@TITLE@", &html_escape(&title)),
            ("@DATA@", &frames.to_json(estimate, truth)),
            ("@SCRIPT@", SCRIPT),
        ],
    )
}

/// Writes the page of `est` (against `truth`) to `out`, whole or not at all; `names`
/// are the estimate's and the truth's names, for the title and the errors.
pub fn write_page(
    est: &Table,
    truth: Option<&Table>,
    names: (&str, Option<&str>),
    out: &Path,
) -> Result<Summary, String> {
    let truth = truth.map(|t| (t, names.1.unwrap_or("the truth")));
    let frames = Frames::new((est, names.0), truth, MAX_FRAMES)?;
    let html = page(&frames, names.0, names.1);
    write_bytes(out, html.as_bytes()).map_err(|e| e.to_string())?;
    Ok(Summary {
        block: frames.block.clone(),
        rows: frames.rows,
        frames: frames.t.len(),
        truth: frames.truth.is_some(),
        sd: frames.sd.is_some(),
    })
}

/// `estc view EST [--truth TRUTH] -o OUT`: refuses an `out` naming an input, reads the
/// tables (errors with file and line) and writes the page; errors name the file.
pub fn write_view(estimate: &Path, truth: Option<&Path>, out: &Path) -> Result<Summary, String> {
    let mut inputs = vec![("the estimate", estimate)];
    inputs.extend(truth.map(|t| ("the truth", t)));
    refuse_overwriting_inputs(out, &inputs)?;
    let est = read_table(estimate)?;
    let tr = truth.map(read_table).transpose()?;
    let est_name = estimate.display().to_string();
    let truth_name = truth.map(|t| t.display().to_string());
    write_page(&est, tr.as_ref(), (&est_name, truth_name.as_deref()), out)
}

#[cfg(test)]
mod tests;
