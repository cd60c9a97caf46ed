//! The parser: tokenises with `proc-macro2`, splits the tokens into items and body
//! statements (`split`), and parses each with `syn` on its own, so that every syntax
//! error of a file is reported. The result is an [`ast::File`] of what did parse.

mod delims;
mod expr;
mod split;

pub use expr::{MAX_NESTING, MAX_TREE_DEPTH};
pub use split::ITEM_KEYWORDS;

use proc_macro2::{Group, TokenStream};
use syn::ext::IdentExt;
use syn::parse::{ParseStream, Parser};
use syn::{Attribute, Expr as SynExpr, ExprLit, Ident, Lit, Meta, Token};

use crate::ast::{self, Body, Item, ItemKind, Name, Stmt};
use crate::diag::Diagnostic;
use crate::model::Span;
use split::Chunk;

use crate::limits::{MAX_COLLECTED_DIAGNOSTICS, MAX_LEX_RETRIES, MAX_LITERAL_LEN};

const EXPECTED_ITEM: &str = "expected an item: `estimator`, `precision`, `period`, `state`, \
                             `param`, `input`, `process` or `measurement`";

/// Converts a `proc-macro2` span to a byte span.
pub(crate) fn sp(s: proc_macro2::Span) -> Span {
    let r = s.byte_range();
    Span {
        start: r.start,
        end: r.end,
    }
}

/// The span from the start of `a` to the end of `b`.
pub(crate) fn join(a: Span, b: Span) -> Span {
    Span {
        start: a.start.min(b.start),
        end: a.end.max(b.end),
    }
}

/// Parses a file; syntax errors go to `diags`.
pub fn parse_file(source: &str, diags: &mut Vec<Diagnostic>) -> ast::File {
    let mut file = ast::File::default();
    let Some(tokens) = tokenise(source, diags) else {
        return file;
    };
    for (index, chunk) in split::items(tokens).into_iter().enumerate() {
        if diags.len() >= MAX_COLLECTED_DIAGNOSTICS {
            diags.push(stopped(chunk.end_span()));
            break;
        }
        let head = chunk.head_names();
        if let Some(at) = split::too_deep(&chunk.tokens, MAX_NESTING) {
            diags.push(
                Diagnostic::new(
                    at,
                    format!("nested too deeply (more than {MAX_NESTING} levels)"),
                )
                .label("this group is too deep"),
            );
            file.broken.push(broken_item(&head));
            continue;
        }
        if let Some((at, len)) = split::long_literal(&chunk.tokens, MAX_LITERAL_LEN) {
            diags.push(too_long(at, len));
            file.broken.push(broken_item(&head));
            continue;
        }
        let end = chunk.end_span();
        let parsed =
            (|input: ParseStream| item(input, index == 0, source, diags)).parse2(chunk.stream());
        match parsed {
            Ok((inner_doc, item)) => {
                push_doc(&mut file.doc, &inner_doc);
                if let Some(item) = item {
                    file.items.push(item);
                }
            }
            Err(e) => {
                syntax_errors(e, end, source, diags);
                file.broken.push(broken_item(&head));
            }
        }
    }
    file
}

/// Whether parsing stopped at [`MAX_COLLECTED_DIAGNOSTICS`] errors.
pub fn stopped_early(diags: &[Diagnostic]) -> bool {
    diags.len() > MAX_COLLECTED_DIAGNOSTICS
}

fn stopped(at: Span) -> Diagnostic {
    Diagnostic::new(at, "too many errors: the rest of the file is not read")
        .label(format!(
            "reading stopped here, after {MAX_COLLECTED_DIAGNOSTICS} errors"
        ))
        .note("expected fewer errors; fix the first ones and check again")
}

fn too_long(at: Span, len: usize) -> Diagnostic {
    Diagnostic::new(at, "literal too long")
        .label(format!(
            "{len} characters, expected at most {MAX_LITERAL_LEN}"
        ))
        .note("an `f64` needs at most 17 significant digits")
}

fn broken_item(head: &[String]) -> (String, Option<String>) {
    (
        head.first().cloned().unwrap_or_default(),
        head.get(1).cloned(),
    )
}

/// Tokenises, blanking out (and reporting) what the lexer cannot read and retrying.
fn tokenise(source: &str, diags: &mut Vec<Diagnostic>) -> Option<TokenStream> {
    let mut text = source.to_string();
    let mut repaired = false;
    for _ in 0..MAX_LEX_RETRIES {
        match text.parse::<TokenStream>() {
            Ok(tokens) => return Some(tokens),
            Err(e) => {
                if !repaired {
                    repaired = true;
                    if delims::repair(&mut text, diags) {
                        continue;
                    }
                }
                let at = sp(e.span());
                let start = at.start.min(text.len());
                let Some(c) = text[start..].chars().next() else {
                    diags.push(unreadable(at, source));
                    return None;
                };
                // An unterminated comment runs to the end of the file, an
                // unterminated string to the end of its line: blank all of it.
                let rest = &text[start..];
                let width = if rest.starts_with("/*") {
                    rest.len()
                } else if c == '"' {
                    rest.find('\n').unwrap_or(rest.len())
                } else {
                    c.len_utf8()
                };
                diags.push(unreadable(
                    Span {
                        start,
                        end: start + c.len_utf8(),
                    },
                    source,
                ));
                text.replace_range(start..start + width, &" ".repeat(width));
            }
        }
    }
    None
}

fn unreadable(at: Span, source: &str) -> Diagnostic {
    let what = source.get(at.start..at.end).unwrap_or("");
    let (message, note) = match what {
        "\"" => ("unterminated string".to_string(), "expected a closing `\"`"),
        "/" => (
            "unterminated block comment".to_string(),
            "expected a closing `*/`",
        ),
        "" => ("unexpected end of file".to_string(), ""),
        w => (
            format!("unexpected character '{}'", w.escape_debug()),
            "expected names, numbers, operators `+ - * / ^ = : ; ,` and brackets",
        ),
    };
    let d = Diagnostic::new(at, message).label("cannot be read here");
    if note.is_empty() {
        d
    } else {
        d.note(note)
    }
}

/// Converts a `syn` error (possibly several) into diagnostics; errors at the end of the
/// input (no span) point at `end`.
fn syntax_errors(e: syn::Error, end: Span, source: &str, diags: &mut Vec<Diagnostic>) {
    for e in e {
        let at = sp(e.span());
        let message = e.to_string();
        let message = message
            .strip_prefix("unexpected end of input, ")
            .unwrap_or(&message)
            .to_string();
        let d = if at.start == 0 && at.end == 0 {
            let label = match message.strip_prefix("expected ") {
                Some(what) => format!("expected {what} after this"),
                None => "the statement ends too early".to_string(),
            };
            Diagnostic::new(end, message).label(label)
        } else {
            let found = source.get(at.start..at.end).unwrap_or("");
            let label = if found.is_empty() || found.chars().count() > 24 || found.contains('\n') {
                "unexpected here".to_string()
            } else {
                format!("found `{found}`")
            };
            Diagnostic::new(at, message).label(label)
        };
        diags.push(d);
    }
}

fn push_doc(doc: &mut String, more: &str) {
    if more.is_empty() {
        return;
    }
    if !doc.is_empty() {
        doc.push('\n');
    }
    doc.push_str(more);
}

/// Doc attributes: `(inner, outer)` docs, each line stripped of one leading space.
fn docs(input: ParseStream, diags: &mut Vec<Diagnostic>) -> syn::Result<(String, String)> {
    let (mut inner, mut outer) = (String::new(), String::new());
    while input.peek(Token![#]) {
        let is_inner = input.peek2(Token![!]);
        let attrs = if is_inner {
            Attribute::parse_inner(input)?
        } else {
            Attribute::parse_outer(input)?
        };
        for attr in attrs {
            let text = match &attr.meta {
                Meta::NameValue(nv) if nv.path.is_ident("doc") => match &nv.value {
                    SynExpr::Lit(ExprLit {
                        lit: Lit::Str(s), ..
                    }) => Some(s.value()),
                    _ => None,
                },
                _ => None,
            };
            let Some(text) = text else {
                let span = syn::spanned::Spanned::span(&attr);
                diags.push(
                    Diagnostic::new(sp(span), "attributes are not supported")
                        .label("expected a `///` doc comment"),
                );
                continue;
            };
            let line = text.strip_prefix(' ').unwrap_or(&text);
            push_doc(if is_inner { &mut inner } else { &mut outer }, line);
        }
    }
    Ok((inner, outer))
}

/// One item, after its docs. Returns the inner (`//!`) doc found before it, and the item
/// (`None` when the chunk was only docs, which is reported).
fn item(
    input: ParseStream,
    first: bool,
    source: &str,
    diags: &mut Vec<Diagnostic>,
) -> syn::Result<(String, Option<Item>)> {
    let docs_start = input.span();
    let (inner, doc) = docs(input, diags)?;
    if !inner.is_empty() && !first {
        diags.push(
            Diagnostic::new(sp(docs_start), "misplaced inner doc comment")
                .label("`//!` comments must come before the first item"),
        );
    }
    if input.is_empty() {
        if !doc.is_empty() {
            diags.push(
                Diagnostic::new(sp(docs_start), "doc comment not followed by an item")
                    .label("expected an item after this"),
            );
        }
        return Ok((inner, None));
    }
    if !input.peek(Ident::peek_any) {
        return Err(input.error(EXPECTED_ITEM));
    }
    let keyword = input.call(Ident::parse_any)?;
    let kind = match keyword.to_string().as_str() {
        "estimator" => {
            let name = name(input, "the estimator's name")?;
            input.parse::<Token![;]>()?;
            ItemKind::Estimator(name)
        }
        "precision" => {
            let name = name(input, "`f32` or `f64`")?;
            input.parse::<Token![;]>()?;
            ItemKind::Precision(name)
        }
        "period" => {
            let name = name(input, "the name of the sample period")?;
            input.parse::<Token![=]>()?;
            let value = expr::expr(input, 0)?;
            input.parse::<Token![;]>()?;
            ItemKind::Period { name, value }
        }
        "state" => {
            let (name, ty) = typed_name(input, "a state block name")?;
            let body = if input.peek(Token![;]) {
                input.parse::<Token![;]>()?;
                Body::default()
            } else if input.peek(syn::token::Brace) {
                body(input, source, diags)?
            } else {
                return Err(input.error("expected `;` or `{`"));
            };
            ItemKind::State { name, ty, body }
        }
        "param" => {
            let (name, ty) = typed_name(input, "a parameter name")?;
            input.parse::<Token![=]>()?;
            let value = expr::expr(input, 0)?;
            input.parse::<Token![;]>()?;
            ItemKind::Param { name, ty, value }
        }
        "input" => {
            let (name, ty) = typed_name(input, "an input name")?;
            input.parse::<Token![;]>()?;
            ItemKind::Input { name, ty }
        }
        "process" => ItemKind::Process(body(input, source, diags)?),
        "measurement" => {
            let (name, ty) = typed_name(input, "a measurement name")?;
            ItemKind::Measurement {
                name,
                ty,
                body: body(input, source, diags)?,
            }
        }
        other => {
            return Err(syn::Error::new(
                keyword.span(),
                format!("unknown item `{other}`; {EXPECTED_ITEM}"),
            ))
        }
    };
    Ok((
        inner,
        Some(Item {
            doc,
            kind,
            keyword: sp(keyword.span()),
        }),
    ))
}

fn name(input: ParseStream, what: &str) -> syn::Result<Name> {
    if input.peek(Ident::peek_any) {
        expr::name(input)
    } else {
        Err(input.error(format!("expected {what}")))
    }
}

/// `name : type`
fn typed_name(input: ParseStream, what: &str) -> syn::Result<(Name, Name)> {
    let n = name(input, what)?;
    input.parse::<Token![:]>()?;
    let ty = name(
        input,
        "a type (`scalar`, `vecN`, `quat`, `matN` or `matNxM`)",
    )?;
    Ok((n, ty))
}

/// A `{ ... }` body: each statement is parsed on its own; errors go to `diags`.
fn body(input: ParseStream, source: &str, diags: &mut Vec<Diagnostic>) -> syn::Result<Body> {
    if !input.peek(syn::token::Brace) {
        return Err(input.error("expected `{`"));
    }
    let group: Group = input.parse()?;
    let mut body = Body::default();
    for chunk in split::statements(group.stream()) {
        if chunk.terminator.is_none() {
            diags.push(
                Diagnostic::new(chunk.end_span(), "expected `;`").label("expected `;` after this"),
            );
        }
        match (|input: ParseStream| stmt(input, diags)).parse2(chunk.stream()) {
            Ok(s) => body.stmts.push(s),
            Err(e) => {
                broken_stmt(&chunk, &mut body);
                syntax_errors(e, chunk.end_span(), source, diags);
            }
        }
    }
    Ok(body)
}

fn broken_stmt(chunk: &Chunk, body: &mut Body) {
    let head = chunk.head_names();
    let key = match head.as_slice() {
        [l, n] if l == "let" => n.clone(),
        [k, ..] => k.clone(),
        [] => return,
    };
    body.broken.push(key);
}

/// `let name = expr` or `key [sub] = expr`, up to the end of the statement.
fn stmt(input: ParseStream, diags: &mut Vec<Diagnostic>) -> syn::Result<Stmt> {
    // Doc comments on statements are allowed and ignored.
    docs(input, diags)?;
    let start = input.span();
    let stmt = if input.peek(Token![let]) {
        input.parse::<Token![let]>()?;
        let name = name(input, "a name after `let`")?;
        input.parse::<Token![=]>()?;
        let value = expr::expr(input, 0)?;
        Stmt::Let { name, value }
    } else {
        let key = name(input, "a statement (`let name = ...;` or `key = ...;`)")?;
        let sub = if input.peek(Ident::peek_any) {
            Some(expr::name(input)?)
        } else {
            None
        };
        input.parse::<Token![=]>()?;
        let value = expr::expr(input, 0)?;
        let span = join(sp(start), value.span);
        Stmt::Assign {
            key,
            sub,
            value,
            span,
        }
    };
    if !input.is_empty() {
        return Err(input.error("expected `;`"));
    }
    Ok(stmt)
}
