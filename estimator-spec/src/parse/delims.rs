//! Recovery from unbalanced brackets, which make the whole file untokenisable: a scan
//! of the source (skipping comments and strings like the lexer) that reports each
//! unclosed opener and stray closer, and blanks them out so the rest can be read.

use crate::diag::Diagnostic;
use crate::limits::MAX_DIAGNOSTICS;
use crate::model::Span;

/// Reports unbalanced delimiters of `text` and replaces them by spaces (offsets are
/// kept). Returns whether anything was found.
/// Past [`MAX_DIAGNOSTICS`] of them, one more error counts the rest.
pub fn repair(text: &mut String, diags: &mut Vec<Diagnostic>) -> bool {
    let bad = unbalanced(text.as_bytes());
    for &(at, c) in bad.iter().take(MAX_DIAGNOSTICS) {
        diags.push(diagnostic(at, c));
    }
    if let Some((at, _)) = bad.get(MAX_DIAGNOSTICS) {
        let more = bad.len() - MAX_DIAGNOSTICS;
        diags.push(
            Diagnostic::new(
                one(*at),
                format!("{more} more unbalanced brackets from here"),
            )
            .label("each is blanked out")
            .note("expected matching `(` `)`, `[` `]` and `{` `}`"),
        );
    }
    for (at, _) in &bad {
        text.replace_range(*at..*at + 1, " ");
    }
    !bad.is_empty()
}

/// The error for the unbalanced delimiter `c` at `at`.
fn diagnostic(at: usize, c: u8) -> Diagnostic {
    match c {
        b'(' | b'[' | b'{' => unclosed(at, c),
        _ => Diagnostic::new(one(at), format!("unexpected closing `{}`", c as char))
            .label("no matching opening bracket"),
    }
}

/// 0, 1, 2 for parentheses, brackets and braces (either side).
fn kind(c: u8) -> usize {
    match c {
        b'(' | b')' => 0,
        b'[' | b']' => 1,
        _ => 2,
    }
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

/// Byte offsets (with the delimiter) of the unbalanced delimiters to blank out, in order.
fn unbalanced(s: &[u8]) -> Vec<(usize, u8)> {
    let mut bad = Vec::new();
    let mut stack: Vec<(usize, u8)> = Vec::new();
    // Openers of each kind on the stack.
    let mut open = [0usize; 3];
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
            c @ (b'(' | b'[' | b'{') => {
                open[kind(c)] += 1;
                stack.push((i, c));
            }
            // Without an opener of its kind on the stack, a closer is stray (checked
            // first: searching the stack each time would be quadratic).
            c @ (b')' | b']' | b'}') if open[kind(c)] == 0 => bad.push((i, c)),
            c @ (b')' | b']' | b'}') => {
                let k = stack
                    .iter()
                    .rposition(|(_, o)| closer(*o) == c)
                    .unwrap_or(0);
                open[kind(c)] -= 1;
                // Openers above the match were never closed.
                for (at, o) in stack.drain(k..).skip(1) {
                    open[kind(o)] -= 1;
                    bad.push((at, o));
                }
            }
            _ => {}
        }
        i += 1;
    }
    bad.extend(stack);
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
