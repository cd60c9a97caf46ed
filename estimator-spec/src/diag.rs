//! Diagnostics: every error of a spec file, with its span, a label on the offending
//! token and notes, rendered with `codespan-reporting`.

use std::fmt;

use codespan_reporting::diagnostic::{Diagnostic as CsDiagnostic, Label};
use codespan_reporting::files::SimpleFile;
use codespan_reporting::term::{self, termcolor::Buffer, Config};

use crate::model::Span;

pub use crate::limits::MAX_DIAGNOSTICS;
use crate::limits::MAX_RENDERED_LINE;

/// One error.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Diagnostic {
    /// What is wrong and, for syntax errors, what was expected.
    pub message: String,
    /// Where (a byte range of the source); `None` for errors about the file as a whole
    /// (it cannot be read).
    pub span: Option<Span>,
    /// Text of the label under the primary span.
    pub label: String,
    /// Further spans with their labels (e.g. "first defined here").
    pub secondary: Vec<(Span, String)>,
    pub notes: Vec<String>,
}

impl Diagnostic {
    pub fn new(span: Span, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            message: message.into(),
            span: Some(span),
            label: String::new(),
            secondary: Vec::new(),
            notes: Vec::new(),
        }
    }

    pub fn label(mut self, label: impl Into<String>) -> Diagnostic {
        self.label = label.into();
        self
    }

    pub fn secondary(mut self, span: Span, label: impl Into<String>) -> Diagnostic {
        self.secondary.push((span, label.into()));
        self
    }

    pub fn note(mut self, note: impl Into<String>) -> Diagnostic {
        self.notes.push(note.into());
        self
    }
}

/// All errors of one file, sorted by position (at most [`MAX_DIAGNOSTICS`], then one
/// that counts the rest).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Diagnostics {
    file_name: String,
    source: String,
    items: Vec<Diagnostic>,
}

impl Diagnostics {
    /// Collects `items` (in any order) for the file `file_name` whose text is `source`.
    /// Spans are clamped to the source so rendering never fails.
    pub fn new(file_name: &str, source: &str, mut items: Vec<Diagnostic>) -> Diagnostics {
        for d in &mut items {
            d.span = d.span.map(|s| clamp(source, s));
            for (s, _) in &mut d.secondary {
                *s = clamp(source, *s);
            }
        }
        // Stable: errors at the same place keep the order they were found in.
        items.sort_by_key(|d| d.span.map_or((0, 0), |s| (s.start, s.end)));
        if items.len() > MAX_DIAGNOSTICS {
            let more = items.len() - MAX_DIAGNOSTICS;
            items.truncate(MAX_DIAGNOSTICS);
            items.push(Diagnostic {
                message: format!("… and {more} more errors not shown"),
                span: None,
                label: String::new(),
                secondary: Vec::new(),
                notes: Vec::new(),
            });
        }
        Diagnostics {
            file_name: file_name.to_string(),
            source: source.to_string(),
            items,
        }
    }

    pub fn len(&self) -> usize {
        self.items.len()
    }

    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    pub fn file_name(&self) -> &str {
        &self.file_name
    }

    /// The diagnostics themselves.
    pub fn diagnostics(&self) -> &[Diagnostic] {
        &self.items
    }

    /// `(message, line, column)` of every error, 1-based; `(message, 0, 0)` for an error
    /// about the whole file.
    pub fn iter(&self) -> impl Iterator<Item = (&str, usize, usize)> + '_ {
        self.items.iter().map(|d| {
            let (line, col) = d
                .span
                .map_or((0, 0), |s| line_column(&self.source, s.start));
            (d.message.as_str(), line, col)
        })
    }

    /// Renders every diagnostic (with ANSI colors when `color`); deterministic without.
    pub fn render(&self, color: bool) -> String {
        self.rendered(color).concat()
    }

    /// Each diagnostic rendered on its own, in order: what [`Diagnostics::render`] joins
    /// (for a tool that reports them one by one, like the `estimator!` macro).
    pub fn rendered(&self, color: bool) -> Vec<String> {
        let file = SimpleFile::new(self.file_name.as_str(), self.source.as_str());
        let config = Config::default();
        let render_one = |d: &Diagnostic| {
            if self.on_long_line(d) {
                return self.plain_line(d);
            }
            let cs = to_codespan(d);
            let rendered = if color {
                let mut buffer = Buffer::ansi();
                term::emit_to_write_style(&mut buffer, &config, &file, &cs)
                    .map(|()| String::from_utf8_lossy(buffer.as_slice()).into_owned())
            } else {
                term::emit_into_string(&config, &file, &cs)
            };
            rendered.unwrap_or_else(|_| self.plain_line(d))
        };
        self.items.iter().map(render_one).collect()
    }

    /// Whether a span of `d` is on a line longer than [`MAX_RENDERED_LINE`] bytes
    /// (codespan would print the whole line for each label).
    fn on_long_line(&self, d: &Diagnostic) -> bool {
        let spans = d
            .span
            .into_iter()
            .chain(d.secondary.iter().map(|(s, _)| *s));
        spans.into_iter().any(|s| {
            let bytes = self.source.as_bytes();
            let at = s.start.min(bytes.len());
            let start = bytes[..at]
                .iter()
                .rposition(|&b| b == b'\n')
                .map_or(0, |i| i + 1);
            let end = bytes[at..]
                .iter()
                .position(|&b| b == b'\n')
                .map_or(bytes.len(), |i| at + i);
            end - start > MAX_RENDERED_LINE
        })
    }

    /// One line per diagnostic, with its location, label and notes but no source: for
    /// diagnostics on over-long lines (and if codespan cannot render, never expected).
    fn plain_line(&self, d: &Diagnostic) -> String {
        let at = |s: Span| {
            let (line, col) = line_column(&self.source, s.start);
            format!("{}:{line}:{col}", self.file_name)
        };
        let mut out = match d.span {
            Some(s) => format!("error: {}\n  --> {}: {}\n", d.message, at(s), d.label),
            None => format!("error: {}\n", d.message),
        };
        for (s, label) in &d.secondary {
            out.push_str(&format!("  --> {}: {label}\n", at(*s)));
        }
        for note in &d.notes {
            out.push_str(&format!("  = {note}\n"));
        }
        out.push('\n');
        out
    }
}

impl fmt::Display for Diagnostics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.render(false))
    }
}

impl std::error::Error for Diagnostics {}

fn to_codespan(d: &Diagnostic) -> CsDiagnostic<()> {
    let mut labels = Vec::new();
    if let Some(s) = d.span {
        labels.push(Label::primary((), s.start..s.end).with_message(&d.label));
    }
    for (s, text) in &d.secondary {
        labels.push(Label::secondary((), s.start..s.end).with_message(text));
    }
    CsDiagnostic::error()
        .with_message(&d.message)
        .with_labels(labels)
        .with_notes(d.notes.clone())
}

/// Clamps a span into the source, on character boundaries.
fn clamp(source: &str, s: Span) -> Span {
    let fix = |mut i: usize| {
        i = i.min(source.len());
        while !source.is_char_boundary(i) {
            i -= 1;
        }
        i
    };
    let start = fix(s.start);
    Span {
        start,
        end: fix(s.end).max(start),
    }
}

/// 1-based line and column (in characters) of a byte offset.
pub fn line_column(source: &str, offset: usize) -> (usize, usize) {
    let offset = clamp(
        source,
        Span {
            start: offset,
            end: offset,
        },
    )
    .start;
    let before = &source[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, before[line_start..].chars().count() + 1)
}
