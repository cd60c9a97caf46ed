//! Token trees flattened in source order, so that the macro's input (spans from the
//! compiler) and the same text lexed again by proc-macro2 (byte offsets) can be matched
//! entry by entry: a diagnostic's byte offset finds an entry of the text, and the entry
//! of the same index is the input token to report it at.

use std::ops::Range;

use proc_macro2::{Delimiter, Span, TokenStream, TokenTree};

/// What a flattened entry is; two streams match when their shapes are equal.
/// Literals are compared by kind only: a doc comment's text may be escaped differently.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Shape {
    Open(char),
    Close(char),
    Ident(String),
    Punct(char),
    Literal,
}

/// Every token of `stream` and every visible delimiter, in source order, with its span.
/// Invisible groups (a `macro_rules!` fragment) are looked through. Iterative, so input
/// nested arbitrarily deep cannot overflow the stack.
pub fn flatten(stream: TokenStream) -> Vec<(Shape, Span)> {
    let mut out = Vec::new();
    // Each level: its remaining tokens and the closing delimiter to emit after them.
    let mut stack = vec![(stream.into_iter(), None)];
    while let Some((tokens, _)) = stack.last_mut() {
        match tokens.next() {
            Some(TokenTree::Group(g)) => {
                let close = delimiters(g.delimiter()).map(|(open, close)| {
                    out.push((Shape::Open(open), g.span_open()));
                    (Shape::Close(close), g.span_close())
                });
                stack.push((g.stream().into_iter(), close));
            }
            Some(TokenTree::Ident(i)) => out.push((Shape::Ident(i.to_string()), i.span())),
            Some(TokenTree::Punct(p)) => out.push((Shape::Punct(p.as_char()), p.span())),
            Some(TokenTree::Literal(l)) => out.push((Shape::Literal, l.span())),
            None => {
                if let Some((_, Some(close))) = stack.pop() {
                    out.push(close);
                }
            }
        }
    }
    out
}

fn delimiters(d: Delimiter) -> Option<(char, char)> {
    match d {
        Delimiter::Parenthesis => Some(('(', ')')),
        Delimiter::Bracket => Some(('[', ']')),
        Delimiter::Brace => Some(('{', '}')),
        Delimiter::None => None,
    }
}

/// The entries of `text` lexed by proc-macro2 with their byte ranges in `text`, or
/// `None` if it does not lex. Call it with proc-macro2 in fallback mode, which is what
/// gives spans byte offsets.
pub fn lex(text: &str) -> Option<Vec<(Shape, Range<usize>)>> {
    let stream: TokenStream = text.parse().ok()?;
    let entries = flatten(stream)
        .into_iter()
        .map(|(shape, span)| (shape, span.byte_range()))
        .collect();
    Some(entries)
}

/// The entries covering the byte span `start..end` of the lexed text: the first entry
/// containing `start` (or the first after it, or the last entry) and the last entry
/// starting before `end` (at least the first one). `None` when there are no entries.
pub fn covering(ranges: &[Range<usize>], start: usize, end: usize) -> Option<(usize, usize)> {
    let first = ranges
        .iter()
        .position(|r| r.start <= start && start < r.end)
        .or_else(|| ranges.iter().position(|r| r.start >= start))
        .or_else(|| ranges.len().checked_sub(1))?;
    let last = ranges
        .iter()
        .rposition(|r| r.start < end)
        .filter(|&k| k > first)
        .unwrap_or(first);
    Some((first, last))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shapes(text: &str) -> Vec<Shape> {
        lex(text).unwrap().into_iter().map(|(s, _)| s).collect()
    }

    #[test]
    fn flattening_is_in_source_order_with_delimiters() {
        let entries = lex("a [b, (1)] ;").unwrap();
        let expected = [
            (Shape::Ident("a".into()), 0..1),
            (Shape::Open('['), 2..3),
            (Shape::Ident("b".into()), 3..4),
            (Shape::Punct(','), 4..5),
            (Shape::Open('('), 6..7),
            (Shape::Literal, 7..8),
            (Shape::Close(')'), 8..9),
            (Shape::Close(']'), 9..10),
            (Shape::Punct(';'), 11..12),
        ];
        assert_eq!(entries, expected);
    }

    #[test]
    fn comments_are_not_entries_and_doc_comments_are_attributes() {
        assert_eq!(shapes("a // b\n/* c */ d"), shapes("a d"));
        assert_eq!(shapes("/// doc\nx"), shapes("#[doc = \" doc\"] x"));
    }

    #[test]
    fn deep_nesting_does_not_overflow() {
        let depth = 100_000;
        let text = format!("{}{}", "(".repeat(depth), ")".repeat(depth));
        assert_eq!(lex(&text).unwrap().len(), 2 * depth);
    }

    #[test]
    fn covering_entries() {
        let ranges = [0..1, 2..5, 6..7];
        assert_eq!(covering(&ranges, 2, 5), Some((1, 1)));
        assert_eq!(covering(&ranges, 0, 7), Some((0, 2)));
        // In whitespace: the next entry; past the end: the last one.
        assert_eq!(covering(&ranges, 1, 1), Some((1, 1)));
        assert_eq!(covering(&ranges, 9, 9), Some((2, 2)));
        assert_eq!(covering(&[], 0, 0), None);
    }
}
