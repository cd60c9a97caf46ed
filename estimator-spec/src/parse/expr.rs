//! Expressions, by recursive descent. Precedence from low to high: `+ -`, `* /`,
//! unary `-`, `^` (right-associative; the exponent is a unary expression, so `x^-1`),
//! postfix indexing `e[i]`, `e[i, j]`, then primaries: numbers, names, calls `f(...)`,
//! `( ... )` and literals `[a, b, ...]`.
//!
//! Recursion is bounded: nesting deeper than [`MAX_NESTING`] and trees higher than
//! [`MAX_TREE_DEPTH`] are errors, not stack overflows.

use proc_macro2::Span as PmSpan;
use syn::ext::IdentExt;
use syn::parse::ParseStream;
use syn::{bracketed, parenthesized, Ident, Lit, Token};

use super::{join, sp};
use crate::ast::{BinOp, Expr, ExprKind, IndexArg, Name};

pub use crate::limits::{MAX_NESTING, MAX_TREE_DEPTH};

type Result<T> = syn::Result<T>;

/// An expression; `depth` is the current nesting.
pub fn expr(input: ParseStream, depth: usize) -> Result<Expr> {
    if depth > MAX_NESTING {
        return Err(input.error(format!(
            "expression nested too deeply (more than {MAX_NESTING} levels)"
        )));
    }
    let mut lhs = term(input, depth)?;
    loop {
        let op = if input.peek(Token![+]) {
            BinOp::Add
        } else if input.peek(Token![-]) {
            BinOp::Sub
        } else {
            return Ok(lhs);
        };
        let op_span = input.parse::<proc_macro2::Punct>()?.span();
        let rhs = term(input, depth)?;
        lhs = binary(op, op_span, lhs, rhs)?;
    }
}

fn term(input: ParseStream, depth: usize) -> Result<Expr> {
    let mut lhs = unary(input, depth)?;
    loop {
        let op = if input.peek(Token![*]) {
            BinOp::Mul
        } else if input.peek(Token![/]) {
            BinOp::Div
        } else {
            return Ok(lhs);
        };
        let op_span = input.parse::<proc_macro2::Punct>()?.span();
        if input.peek(Token![*]) {
            return Err(input.error("expected an expression (write powers as `x^2`)"));
        }
        let rhs = unary(input, depth)?;
        lhs = binary(op, op_span, lhs, rhs)?;
    }
}

fn binary(op: BinOp, op_span: PmSpan, lhs: Expr, rhs: Expr) -> Result<Expr> {
    let span = join(lhs.span, rhs.span);
    let kind = ExprKind::Binary {
        op,
        op_span: sp(op_span),
        lhs: Box::new(lhs),
        rhs: Box::new(rhs),
    };
    checked(kind, span, op_span)
}

/// Builds a node, refusing trees higher than [`MAX_TREE_DEPTH`].
fn checked(kind: ExprKind, span: crate::model::Span, at: PmSpan) -> Result<Expr> {
    let e = Expr::new(kind, span);
    if e.depth > MAX_TREE_DEPTH {
        return Err(syn::Error::new(
            at,
            format!("expression too long or too deeply nested (more than {MAX_TREE_DEPTH} levels)"),
        ));
    }
    Ok(e)
}

fn nested(input: ParseStream, depth: usize) -> Result<usize> {
    if depth >= MAX_NESTING {
        return Err(input.error(format!(
            "expression nested too deeply (more than {MAX_NESTING} levels)"
        )));
    }
    Ok(depth + 1)
}

fn unary(input: ParseStream, depth: usize) -> Result<Expr> {
    if input.peek(Token![-]) {
        let minus = input.parse::<proc_macro2::Punct>()?.span();
        let operand = unary(input, nested(input, depth)?)?;
        let span = join(sp(minus), operand.span);
        return checked(ExprKind::Neg(Box::new(operand)), span, minus);
    }
    power(input, depth)
}

fn power(input: ParseStream, depth: usize) -> Result<Expr> {
    let base = postfix(input, depth)?;
    if !input.peek(Token![^]) {
        return Ok(base);
    }
    let caret = input.parse::<proc_macro2::Punct>()?.span();
    let exponent = unary(input, nested(input, depth)?)?;
    let span = join(base.span, exponent.span);
    checked(
        ExprKind::Pow(Box::new(base), Box::new(exponent)),
        span,
        caret,
    )
}

fn postfix(input: ParseStream, depth: usize) -> Result<Expr> {
    let mut e = primary(input, depth)?;
    while input.peek(syn::token::Bracket) {
        let content;
        let brackets = bracketed!(content in input);
        let mut indices = Vec::new();
        loop {
            let lit = match content.parse::<Lit>() {
                Ok(Lit::Int(i)) if i.suffix().is_empty() => i,
                _ => return Err(content.error("expected an integer index (a constant like `0`)")),
            };
            let value = lit
                .base10_parse::<usize>()
                .map_err(|_| syn::Error::new(lit.span(), "index too large"))?;
            indices.push(IndexArg {
                value,
                span: sp(lit.span()),
            });
            if content.is_empty() {
                break;
            }
            content.parse::<Token![,]>()?;
        }
        let close = brackets.span.join();
        let span = join(e.span, sp(close));
        e = checked(ExprKind::Index(Box::new(e), indices), span, close)?;
    }
    Ok(e)
}

fn primary(input: ParseStream, depth: usize) -> Result<Expr> {
    if input.peek(syn::LitInt) || input.peek(syn::LitFloat) {
        return number(input);
    }
    if input.peek(Ident::peek_any) {
        let name = name(input)?;
        if !input.peek(syn::token::Paren) {
            let span = name.span;
            return Ok(Expr::new(ExprKind::Name(name), span));
        }
        let content;
        let parens = parenthesized!(content in input);
        let args = comma_list(&content, nested(input, depth)?)?;
        let span = join(name.span, sp(parens.span.join()));
        return checked(ExprKind::Call(name, args), span, parens.span.join());
    }
    if input.peek(syn::token::Paren) {
        let content;
        let parens = parenthesized!(content in input);
        let mut inner = expr(&content, nested(input, depth)?)?;
        if !content.is_empty() {
            return Err(content.error("expected `)`"));
        }
        inner.span = sp(parens.span.join());
        return Ok(inner);
    }
    if input.peek(syn::token::Bracket) {
        let content;
        let brackets = bracketed!(content in input);
        let span = brackets.span.join();
        if content.is_empty() {
            return Err(syn::Error::new(
                span,
                "empty literal: expected at least one element",
            ));
        }
        let elements = comma_list(&content, nested(input, depth)?)?;
        return checked(ExprKind::Literal(elements), sp(span), span);
    }
    Err(input.error("expected an expression"))
}

/// `a, b, c` with an optional trailing comma, up to the end of `content`.
fn comma_list(content: ParseStream, depth: usize) -> Result<Vec<Expr>> {
    let mut out = Vec::new();
    while !content.is_empty() {
        out.push(expr(content, depth)?);
        if content.is_empty() {
            break;
        }
        content.parse::<Token![,]>()?;
    }
    Ok(out)
}

fn number(input: ParseStream) -> Result<Expr> {
    let lit: Lit = input.parse()?;
    let (digits, suffix) = match &lit {
        Lit::Int(i) => (i.base10_digits().to_string(), i.suffix().to_string()),
        Lit::Float(f) => (f.base10_digits().to_string(), f.suffix().to_string()),
        _ => return Err(syn::Error::new(lit.span(), "expected a number")),
    };
    if !suffix.is_empty() {
        return Err(syn::Error::new(
            lit.span(),
            format!("unexpected suffix `{suffix}` on a number"),
        ));
    }
    match digits.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(Expr::new(ExprKind::Num(v), sp(lit.span()))),
        _ => Err(syn::Error::new(lit.span(), "number out of range")),
    }
}

/// An identifier (keywords of Rust included: the language has its own).
pub fn name(input: ParseStream) -> Result<Name> {
    let id = input.call(Ident::parse_any)?;
    Ok(Name {
        text: id.unraw().to_string(),
        span: sp(id.span()),
    })
}
