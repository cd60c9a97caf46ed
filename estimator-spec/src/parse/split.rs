//! Splitting a token stream into items and statements, so that each is parsed on its
//! own and one syntax error does not hide the others.
//!
//! An item ends at a top-level `;`, right after a top-level `{...}` group, or just
//! before the next item keyword or doc comment (a forgotten `;`). A statement of a
//! body ends at a `;` of the body.

use proc_macro2::{Delimiter, TokenStream, TokenTree};

use super::sp;
use crate::model::Span;

/// Keywords that start a top-level item.
pub const ITEM_KEYWORDS: [&str; 8] = [
    "estimator",
    "precision",
    "period",
    "state",
    "param",
    "input",
    "process",
    "measurement",
];

/// A run of tokens to parse as one item or statement.
pub struct Chunk {
    pub tokens: Vec<TokenTree>,
    /// The `;` that ended a statement (not part of `tokens`).
    pub terminator: Option<Span>,
}

impl Chunk {
    pub fn stream(&self) -> TokenStream {
        self.tokens.iter().cloned().collect()
    }

    /// Where to point when the input ends too early: the `;` if any, else the last token.
    pub fn end_span(&self) -> Span {
        self.terminator
            .or_else(|| self.tokens.last().map(|t| sp(t.span())))
            .unwrap_or_default()
    }

    /// The first (up to) two identifiers after any attributes (`#[...]`), for recovery:
    /// an item's keyword and name, a statement's key (or `let` and the bound name).
    pub fn head_names(&self) -> Vec<String> {
        let mut rest = &self.tokens[..];
        while let [TokenTree::Punct(p), tail @ ..] = rest {
            if p.as_char() != '#' {
                break;
            }
            rest = tail;
            if let [TokenTree::Punct(b), tail @ ..] = rest {
                if b.as_char() == '!' {
                    rest = tail;
                }
            }
            if let [TokenTree::Group(g), tail @ ..] = rest {
                if g.delimiter() == Delimiter::Bracket {
                    rest = tail;
                }
            }
        }
        rest.iter()
            .take(2)
            .map_while(|t| match t {
                TokenTree::Ident(id) => Some(id.to_string()),
                _ => None,
            })
            .collect()
    }
}

fn is_punct(t: &TokenTree, c: char) -> bool {
    matches!(t, TokenTree::Punct(p) if p.as_char() == c)
}

fn is_item_keyword(t: &TokenTree) -> bool {
    matches!(t, TokenTree::Ident(id) if ITEM_KEYWORDS.contains(&id.to_string().as_str()))
}

/// Splits the top level of a file into items (see the module doc).
pub fn items(stream: TokenStream) -> Vec<Chunk> {
    let tokens: Vec<TokenTree> = stream.into_iter().collect();
    let mut chunks = Vec::new();
    let mut current: Vec<TokenTree> = Vec::new();
    let mut has_body = false;
    let mut flush = |current: &mut Vec<TokenTree>, has_body: &mut bool| {
        if !current.is_empty() {
            chunks.push(Chunk {
                tokens: std::mem::take(current),
                terminator: None,
            });
        }
        *has_body = false;
    };
    let mut i = 0;
    while i < tokens.len() {
        let t = &tokens[i];
        if is_punct(t, '#') {
            if has_body {
                flush(&mut current, &mut has_body);
            }
            current.push(t.clone());
            i += 1;
            if tokens.get(i).is_some_and(|t| is_punct(t, '!')) {
                current.push(tokens[i].clone());
                i += 1;
            }
            if let Some(TokenTree::Group(g)) = tokens.get(i) {
                if g.delimiter() == Delimiter::Bracket {
                    current.push(tokens[i].clone());
                    i += 1;
                }
            }
            continue;
        }
        // A keyword right after another keyword is a (reserved) name: keep it.
        let after_keyword = current.last().is_some_and(is_item_keyword);
        if has_body && is_item_keyword(t) && !after_keyword {
            flush(&mut current, &mut has_body);
        }
        current.push(t.clone());
        has_body = true;
        let ends = is_punct(t, ';')
            || matches!(t, TokenTree::Group(g) if g.delimiter() == Delimiter::Brace);
        if ends {
            flush(&mut current, &mut has_body);
        }
        i += 1;
    }
    flush(&mut current, &mut has_body);
    chunks
}

/// Splits a body at its `;`s; empty statements are dropped.
pub fn statements(stream: TokenStream) -> Vec<Chunk> {
    let mut chunks = Vec::new();
    let mut current = Vec::new();
    for t in stream {
        if is_punct(&t, ';') {
            if !current.is_empty() {
                chunks.push(Chunk {
                    tokens: std::mem::take(&mut current),
                    terminator: Some(sp(t.span())),
                });
            }
        } else {
            current.push(t);
        }
    }
    if !current.is_empty() {
        chunks.push(Chunk {
            tokens: current,
            terminator: None,
        });
    }
    chunks
}

/// The first group nested deeper than `limit` levels, if any (checked without recursion,
/// before the recursive parser sees the tokens).
pub fn too_deep(tokens: &[TokenTree], limit: usize) -> Option<Span> {
    let mut stack: Vec<proc_macro2::token_stream::IntoIter> = Vec::new();
    let mut groups: Vec<TokenStream> = Vec::new();
    for t in tokens {
        if let TokenTree::Group(g) = t {
            groups.push(g.stream());
            if limit == 0 {
                return Some(sp(g.span_open()));
            }
        }
    }
    for g in groups {
        stack.push(g.into_iter());
        while let Some(top) = stack.last_mut() {
            match top.next() {
                Some(TokenTree::Group(g)) => {
                    if stack.len() >= limit {
                        return Some(sp(g.span_open()));
                    }
                    stack.push(g.stream().into_iter());
                }
                Some(_) => {}
                None => {
                    stack.pop();
                }
            }
        }
    }
    None
}

/// The first numeric literal longer than `limit` characters and its length, if any
/// (checked without recursion, before `syn` converts any literal: it does so in
/// quadratic time). String literals (doc comments) are not numbers and not limited.
pub fn long_literal(tokens: &[TokenTree], limit: usize) -> Option<(Span, usize)> {
    let all: TokenStream = tokens.iter().cloned().collect();
    let mut stack = vec![all.into_iter()];
    while let Some(top) = stack.last_mut() {
        match top.next() {
            Some(TokenTree::Literal(l)) => {
                let text = l.to_string();
                let len = text.chars().count();
                if len > limit && text.starts_with(|c: char| c.is_ascii_digit()) {
                    return Some((sp(l.span()), len));
                }
            }
            Some(TokenTree::Group(g)) => stack.push(g.stream().into_iter()),
            Some(_) => {}
            None => {
                stack.pop();
            }
        }
    }
    None
}
