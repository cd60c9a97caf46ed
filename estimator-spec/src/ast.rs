//! The syntax tree of a spec file, as written: names are unresolved, expressions are
//! untyped and constants unevaluated. Produced by [`crate::parse`], consumed by
//! the checker (`check`); every node carries its byte span for diagnostics.

use crate::model::Span;

/// An identifier with its span.
#[derive(Clone, Debug, PartialEq)]
pub struct Name {
    pub text: String,
    pub span: Span,
}

/// Binary operators as written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
}

impl BinOp {
    pub fn symbol(self) -> &'static str {
        match self {
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
        }
    }
}

/// One index inside `[...]`, with its span.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IndexArg {
    pub value: usize,
    pub span: Span,
}

/// An untyped expression. `depth` is the height of the tree (a leaf has depth 1); the
/// parser refuses trees higher than [`crate::parse::MAX_TREE_DEPTH`] so that every later
/// recursive walk is bounded.
#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
    pub depth: usize,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    Num(f64),
    Name(Name),
    Neg(Box<Expr>),
    Binary {
        op: BinOp,
        op_span: Span,
        lhs: Box<Expr>,
        rhs: Box<Expr>,
    },
    /// `base ^ exponent`; the checker requires a constant integer exponent.
    Pow(Box<Expr>, Box<Expr>),
    /// `e[i]` or `e[i, j]`: one bracket of indices.
    Index(Box<Expr>, Vec<IndexArg>),
    Call(Name, Vec<Expr>),
    Literal(Vec<Expr>),
}

impl Expr {
    pub fn new(kind: ExprKind, span: Span) -> Expr {
        let depth = 1 + match &kind {
            ExprKind::Num(_) | ExprKind::Name(_) => 0,
            ExprKind::Neg(e) | ExprKind::Index(e, _) => e.depth,
            ExprKind::Binary { lhs, rhs, .. } => lhs.depth.max(rhs.depth),
            ExprKind::Pow(a, b) => a.depth.max(b.depth),
            ExprKind::Call(_, args) | ExprKind::Literal(args) => {
                args.iter().map(|a| a.depth).max().unwrap_or(0)
            }
        };
        Expr { kind, span, depth }
    }
}

/// A statement of a `process`, `measurement` or `state` body.
#[derive(Clone, Debug, PartialEq)]
pub enum Stmt {
    /// `let name = value;`
    Let { name: Name, value: Expr },
    /// `key = value;` or `key sub = value;` (e.g. `noise density = 1e-4;`); in a process
    /// body the key is the state block the equation is for.
    Assign {
        key: Name,
        sub: Option<Name>,
        value: Expr,
        span: Span,
    },
}

/// The statements of a `{ ... }` body, plus the keys of statements that failed to parse
/// (so the checker does not also report them as missing or unknown).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Body {
    pub stmts: Vec<Stmt>,
    pub broken: Vec<String>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ItemKind {
    Estimator(Name),
    Precision(Name),
    Period { name: Name, value: Expr },
    State { name: Name, ty: Name, body: Body },
    Param { name: Name, ty: Name, value: Expr },
    Input { name: Name, ty: Name },
    Process(Body),
    Measurement { name: Name, ty: Name, body: Body },
}

/// A top-level item with its `///` documentation.
#[derive(Clone, Debug, PartialEq)]
pub struct Item {
    pub doc: String,
    pub kind: ItemKind,
    /// The item's keyword, for diagnostics about the item as a whole.
    pub keyword: Span,
}

/// A whole parsed file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct File {
    /// The `//!` documentation.
    pub doc: String,
    pub items: Vec<Item>,
    /// Items that failed to parse: their keyword and, when it was readable, their name.
    pub broken: Vec<(String, Option<String>)>,
}
