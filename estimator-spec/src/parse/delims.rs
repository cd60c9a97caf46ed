//! Recovery from unbalanced brackets, which make the whole file untokenisable: a scan
//! of the source (skipping comments and strings like the lexer) that reports each
//! unclosed opener and stray closer, and blanks them out so the rest can be read.

use crate::diag::Diagnostic;
use crate::model::Span;

/// Reports unbalanced delimiters of `text` and replaces them by spaces (offsets are
/// kept). Returns whether anything was found.
pub fn repair(text: &mut String, diags: &mut Vec<Diagnostic>) -> bool {
    let bad = unbalanced(text.as_bytes());
    for (at, d) in &bad {
        diags.push(d.clone());
        text.replace_range(*at..*at + 1, " ");
    }
    !bad.is_empty()
}

fn closer(open: u8) -> u8 {
    match open {
        b'(' => b')',
        b'[' => b']',
        _ => b'}',
    }
}

fn one(at: usize) -> Span {
    Span {
        start: at,
        end: at + 1,
    }
}

fn unclosed(at: usize, open: u8) -> Diagnostic {
    Diagnostic::new(one(at), format!("unclosed `{}`", open as char))
        .label(format!("expected a matching `{}`", closer(open) as char))
}

/// Byte offsets (with their diagnostics) of delimiters to blank out.
fn unbalanced(s: &[u8]) -> Vec<(usize, Diagnostic)> {
    let mut bad = Vec::new();
    let mut stack: Vec<(usize, u8)> = Vec::new();
    let mut i = 0;
    while i < s.len() {
        match s[i] {
            b'/' if s.get(i + 1) == Some(&b'/') => {
                while i < s.len() && s[i] != b'\n' {
                    i += 1;
                }
            }
            b'/' if s.get(i + 1) == Some(&b'*') => i = skip_block_comment(s, i),
            b'"' => i = skip_string(s, i),
            c @ (b'(' | b'[' | b'{') => stack.push((i, c)),
            c @ (b')' | b']' | b'}') => match stack.iter().rposition(|(_, o)| closer(*o) == c) {
                // Openers above the match were never closed.
                Some(k) => {
                    for (at, open) in stack.drain(k..).skip(1) {
                        bad.push((at, unclosed(at, open)));
                    }
                }
                None => bad.push((
                    i,
                    Diagnostic::new(one(i), format!("unexpected closing `{}`", c as char))
                        .label("no matching opening bracket"),
                )),
            },
            _ => {}
        }
        i += 1;
    }
    for (at, open) in stack {
        bad.push((at, unclosed(at, open)));
    }
    bad.sort_by_key(|(at, _)| *at);
    bad
}

/// Index of the last byte of a (nested) block comment starting at `i`.
fn skip_block_comment(s: &[u8], mut i: usize) -> usize {
    let mut depth = 0usize;
    while i + 1 < s.len() {
        if s[i] == b'/' && s[i + 1] == b'*' {
            depth += 1;
            i += 2;
        } else if s[i] == b'*' && s[i + 1] == b'/' {
            depth -= 1;
            i += 2;
            if depth == 0 {
                return i - 1;
            }
        } else {
            i += 1;
        }
    }
    s.len()
}

/// Index of the closing quote of a string starting at `i`.
fn skip_string(s: &[u8], mut i: usize) -> usize {
    i += 1;
    while i < s.len() {
        match s[i] {
            b'\\' => i += 2,
            b'"' => return i,
            _ => i += 1,
        }
    }
    s.len()
}
