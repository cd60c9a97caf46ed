//! Is a generated file up to date? The comparison behind `estc gen --check` and the build
//! API's check mode (`estc_build::Config::check`), in one place: equal bytes or a short
//! summary of where the file and the module generated now differ.

use std::fmt::Write as _;
use std::path::Path;

/// Longest excerpt of a differing line shown in a summary, in characters.
const EXCERPT: usize = 100;

/// `Ok` when the file at `path` holds exactly `generated`; otherwise a short message: the
/// file is missing or unreadable, or a [`diff_summary`] of how it differs.
pub fn check_file(path: &Path, generated: &str) -> Result<(), String> {
    let shown = path.display();
    let bytes = match std::fs::read(path) {
        Ok(bytes) => bytes,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(format!(
                "`{shown}` does not exist (the spec generates {} lines)",
                generated.lines().count()
            ))
        }
        Err(e) => return Err(format!("cannot read `{shown}`: {e}")),
    };
    if bytes == generated.as_bytes() {
        return Ok(());
    }
    let summary = diff_summary(&String::from_utf8_lossy(&bytes), generated)
        .unwrap_or_else(|| "it is not valid UTF-8".to_owned());
    Err(format!("`{shown}` is stale: {summary}"))
}

/// `None` when `on_disk` equals `generated`; otherwise how they differ, in a few lines:
/// both line counts, the first differing line, the span of lines between the common
/// start and the common end, and that first line of each.
pub fn diff_summary(on_disk: &str, generated: &str) -> Option<String> {
    if on_disk == generated {
        return None;
    }
    if on_disk.replace("\r\n", "\n") == generated {
        return Some("only the line endings differ (CRLF in the file, LF generated)".to_owned());
    }
    if on_disk.trim_end_matches('\n') == generated.trim_end_matches('\n') {
        return Some("only the newlines at the end of the file differ".to_owned());
    }
    let old: Vec<&str> = on_disk.split('\n').collect();
    let new: Vec<&str> = generated.split('\n').collect();
    let prefix = old.iter().zip(&new).take_while(|(a, b)| a == b).count();
    let room = old.len().min(new.len()) - prefix;
    let suffix = old
        .iter()
        .rev()
        .zip(new.iter().rev())
        .take(room)
        .take_while(|(a, b)| a == b)
        .count();
    let (old_end, new_end) = (old.len() - suffix, new.len() - suffix);
    let (old_span, new_span) = (span(prefix, old_end), span(prefix, new_end));
    let mut out = match on_disk.lines().count() {
        1 => "1 line".to_owned(),
        n => format!("{n} lines"),
    };
    let _ = write!(out, ", the spec generates {}; ", generated.lines().count());
    if old_end == new_end {
        let verb = if old_end - prefix == 1 {
            "differs"
        } else {
            "differ"
        };
        let _ = write!(out, "{old_span} {verb}");
    } else {
        let _ = write!(
            out,
            "first difference at line {}: {old_span} of the file, {new_span} generated",
            prefix + 1
        );
    }
    if let Some(line) = old.get(prefix).filter(|_| prefix < old_end) {
        let _ = write!(out, "\n  - {}", excerpt(line));
    }
    if let Some(line) = new.get(prefix).filter(|_| prefix < new_end) {
        let _ = write!(out, "\n  + {}", excerpt(line));
    }
    Some(out)
}

/// Lines `start + 1 ..= end` (1-based) in words; an empty span is a place between lines.
fn span(start: usize, end: usize) -> String {
    match end.saturating_sub(start) {
        0 => format!("no line (before line {})", start + 1),
        1 => format!("line {}", start + 1),
        _ => format!("lines {}-{end}", start + 1),
    }
}

fn excerpt(line: &str) -> String {
    let line = line.trim_end_matches('\r');
    if line.chars().count() <= EXCERPT {
        return line.to_owned();
    }
    let mut short: String = line.chars().take(EXCERPT).collect();
    short.push('…');
    short
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_texts_have_no_summary() {
        assert_eq!(diff_summary("a\nb\n", "a\nb\n"), None);
        assert_eq!(diff_summary("", ""), None);
    }

    #[test]
    fn summaries_name_the_differing_lines() {
        // (on disk, generated, what the summary says, in order)
        let cases: [(&str, &str, &[&str]); 7] = [
            (
                "a\nb\nc\nd\n",
                "a\nB\nc\nd\n",
                &[
                    "4 lines, the spec generates 4; line 2 differs",
                    "- b",
                    "+ B",
                ],
            ),
            (
                "a\nb\nc\n",
                "a\nb\nx\ny\nc\n",
                &[
                    "3 lines, the spec generates 5",
                    "line 3:",
                    "no line (before line 3) of the file",
                    "lines 3-4 generated",
                    "+ x",
                ],
            ),
            (
                "a\nb\nx\ny\nc\n",
                "a\nb\nc\n",
                &[
                    "5 lines, the spec generates 3",
                    "line 3:",
                    "lines 3-4 of the file",
                    "no line (before line 3) generated",
                    "- x",
                ],
            ),
            (
                "a\nb\nc\nd\ne\n",
                "A\nb\nc\nd\nE\n",
                &[
                    "5 lines, the spec generates 5; lines 1-5 differ",
                    "- a",
                    "+ A",
                ],
            ),
            (
                "",
                "a\n",
                &["0 lines, the spec generates 1", "line 1:", "+ a"],
            ),
            ("a\r\nb\r\n", "a\nb\n", &["only the line endings differ"]),
            (
                "a\nb",
                "a\nb\n",
                &["only the newlines at the end of the file differ"],
            ),
        ];
        for (old, new, parts) in cases {
            let summary = diff_summary(old, new).expect("texts differ");
            let mut rest = summary.as_str();
            for part in parts {
                let at = rest.find(part).unwrap_or_else(|| {
                    panic!("{old:?} vs {new:?}: no `{part}` (in order) in\n{summary}")
                });
                rest = &rest[at + part.len()..];
            }
        }
    }

    #[test]
    fn long_lines_are_cut() {
        let long = "x".repeat(500);
        let summary = diff_summary(&long, "y").expect("differ");
        assert!(summary.len() < 200, "{summary}");
        assert!(summary.contains('…'), "{summary}");
    }

    #[test]
    fn check_file_reports_missing_stale_and_fresh_files() {
        let dir = std::env::temp_dir().join(format!("codegen_stale_{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("m.rs");
        let missing = check_file(&path, "a\nb\n").expect_err("missing");
        assert!(
            missing.contains("does not exist (the spec generates 2 lines)"),
            "{missing}"
        );
        std::fs::write(&path, "a\nc\n").expect("write");
        let stale = check_file(&path, "a\nb\n").expect_err("stale");
        assert!(
            stale.contains("m.rs` is stale: ") && stale.contains("line 2 differs"),
            "{stale}"
        );
        std::fs::write(&path, "a\nb\n").expect("write");
        assert_eq!(check_file(&path, "a\nb\n"), Ok(()));
        std::fs::write(&path, b"a\n\xff\n").expect("write");
        let bad = check_file(&path, "a\n\u{fffd}\n").expect_err("not UTF-8");
        assert!(bad.contains("not valid UTF-8"), "{bad}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
