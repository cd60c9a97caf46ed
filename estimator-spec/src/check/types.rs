//! Typing: resolves the names of an [`ast::Expr`] and computes every node's shape,
//! producing a [`model::Expr`]. Returns `None` after reporting an error, and reports
//! nothing more about an expression whose part is already wrong.

use crate::ast::{self, ExprKind as A, Name};
use crate::diag::Diagnostic;
use crate::limits::{MAX_DIAGNOSTICS, MAX_EXPONENT, MAX_TYPE_LEN};
use crate::model::{BinOp, Builtin, Expr, ExprKind as M, Shape, Span};

use super::names::{builtin, suggest, Global, Names, BUILTINS};

/// A `let` visible in a block.
#[derive(Clone, Debug)]
pub struct Local {
    pub name: String,
    pub shape: Shape,
}

/// Where an expression is typed.
pub struct Scope<'a> {
    pub names: &'a Names,
    /// `let`s defined so far in the enclosing block, in order.
    pub locals: &'a [Local],
    /// `let`s of the block that failed: their uses are not reported.
    pub broken_locals: &'a [String],
    /// A constant expression: only numbers, `pi`, operators, literals and built-ins.
    pub constant: bool,
}

impl Scope<'_> {
    pub fn typed(&self, e: &ast::Expr, diags: &mut Vec<Diagnostic>) -> Option<Expr> {
        Typer { scope: self, diags }.expr(e)
    }
}

struct Typer<'s, 'd> {
    scope: &'s Scope<'s>,
    diags: &'d mut Vec<Diagnostic>,
}

fn node(kind: M, shape: Shape, span: Span) -> Option<Expr> {
    Some(Expr { kind, shape, span })
}

impl Typer<'_, '_> {
    fn error(&mut self, d: Diagnostic) -> Option<Expr> {
        self.diags.push(d);
        None
    }

    /// Types `e`; a value of more than [`MAX_TYPE_LEN`] elements is an error (it would
    /// make constant evaluation and code generation arbitrarily slow).
    fn expr(&mut self, e: &ast::Expr) -> Option<Expr> {
        let typed = self.shaped(e)?;
        let n = typed.shape.len();
        if n > MAX_TYPE_LEN {
            return self.error(
                Diagnostic::new(e.span, "value too large")
                    .label(format!("this is {} ({n} elements)", typed.shape))
                    .note(format!(
                        "expected at most {MAX_TYPE_LEN} elements, like a declared type"
                    )),
            );
        }
        Some(typed)
    }

    fn shaped(&mut self, e: &ast::Expr) -> Option<Expr> {
        match &e.kind {
            A::Num(v) => node(M::Num(*v), Shape::Scalar, e.span),
            A::Name(n) => self.name(n),
            A::Neg(inner) => {
                let inner = self.expr(inner)?;
                let shape = inner.shape;
                node(M::Neg(Box::new(inner)), shape, e.span)
            }
            A::Binary {
                op,
                op_span,
                lhs,
                rhs,
            } => {
                let (l, r) = (self.expr(lhs), self.expr(rhs));
                self.binary(*op, *op_span, l?, r?, e.span)
            }
            A::Pow(base, exponent) => {
                let base = self.expr(base)?;
                self.pow(base, exponent, e.span)
            }
            A::Index(inner, indices) => {
                let inner = self.expr(inner)?;
                self.index(inner, indices, e.span)
            }
            A::Call(f, args) => {
                let typed: Vec<Option<Expr>> = args.iter().map(|a| self.expr(a)).collect();
                let typed: Option<Vec<Expr>> = typed.into_iter().collect();
                self.call(f, typed, e.span)
            }
            A::Literal(elements) => {
                let typed: Vec<Option<Expr>> = elements.iter().map(|a| self.expr(a)).collect();
                let typed: Option<Vec<Expr>> = typed.into_iter().collect();
                self.literal(typed?, e.span)
            }
        }
    }

    fn name(&mut self, n: &Name) -> Option<Expr> {
        let scope = self.scope;
        let local = scope.locals.iter().rposition(|l| l.name == n.text);
        let global = scope.names.get(&n.text).map(|(g, _)| g);
        let resolved = match (local, global) {
            (Some(i), _) => (M::Local(i), scope.locals[i].shape, "a `let` binding"),
            (None, Some(g)) => match g {
                Global::State(i, t) => (M::State(i), t.shape(), g.describe()),
                Global::Param(i, t) => (M::Param(i), t.shape(), g.describe()),
                Global::Input(i, t) => (M::Input(i), t.shape(), g.describe()),
                Global::Period => (M::Period, Shape::Scalar, g.describe()),
                Global::Broken => return None,
                Global::Measurement => {
                    return self.error(
                        Diagnostic::new(
                            n.span,
                            format!("`{}` is a measurement, not a value", n.text),
                        )
                        .label("expected a state, parameter, input, period or `let`"),
                    )
                }
            },
            (None, None) if n.text == "pi" => {
                return node(M::Num(std::f64::consts::PI), Shape::Scalar, n.span)
            }
            (None, None) => return self.unknown(n),
        };
        let (kind, shape, what) = resolved;
        if scope.constant {
            return self.error(
                Diagnostic::new(n.span, "expected a constant expression")
                    .label(format!("`{}` is {what}, not a constant", n.text))
                    .note("constants are numbers, `pi`, arithmetic, `[...]` literals and built-in functions"),
            );
        }
        node(kind, shape, n.span)
    }

    fn unknown(&mut self, n: &Name) -> Option<Expr> {
        let scope = self.scope;
        if scope.broken_locals.contains(&n.text) || scope.names.is_broken(&n.text) {
            return None;
        }
        if let Some(b) = builtin(&n.text) {
            return self.error(
                Diagnostic::new(n.span, format!("`{}` is a function, not a value", b.name()))
                    .label(format!("expected a call like `{}(...)`", b.name())),
            );
        }
        let mut d =
            Diagnostic::new(n.span, format!("unknown name `{}`", n.text)).label("not defined");
        if scope.constant {
            d = d.note(
                "constants may use numbers, `pi`, arithmetic, literals and built-in functions",
            );
        } else {
            // Past the printed errors the search is skipped: it costs one edit distance
            // per declared name (thousands of unknown names against thousands of
            // declarations took minutes).
            let candidates = scope
                .locals
                .iter()
                .map(|l| l.name.as_str())
                .chain(scope.names.all())
                .chain(std::iter::once("pi"));
            let suggestion = if self.diags.len() < MAX_DIAGNOSTICS {
                suggest(&n.text, candidates)
            } else {
                None
            };
            d = match suggestion {
                Some(s) => d.note(format!("did you mean `{s}`?")),
                None => d.note("expected a state, parameter, input, the period, a `let` or `pi`"),
            };
        }
        self.error(d)
    }

    fn binary(
        &mut self,
        op: ast::BinOp,
        op_span: Span,
        l: Expr,
        r: Expr,
        span: Span,
    ) -> Option<Expr> {
        let (ls, rs) = (l.shape, r.shape);
        let mismatch = |msg: String, label: &str| {
            Diagnostic::new(op_span, msg)
                .label(label.to_string())
                .secondary(l.span, format!("this is {ls}"))
                .secondary(r.span, format!("this is {rs}"))
        };
        let (model_op, shape) = match op {
            ast::BinOp::Add | ast::BinOp::Sub => {
                if ls != rs {
                    let sym = op.symbol();
                    return self.error(mismatch(
                        format!("shape mismatch in `{sym}`: {ls} {sym} {rs}"),
                        "operands must have the same shape",
                    ));
                }
                let m = if op == ast::BinOp::Add {
                    BinOp::Add
                } else {
                    BinOp::Sub
                };
                (m, ls)
            }
            ast::BinOp::Mul => match product(ls, rs) {
                Ok(shape) => (BinOp::Mul, shape),
                Err(why) => {
                    return self.error(mismatch(format!("cannot multiply {ls} by {rs}"), why))
                }
            },
            ast::BinOp::Div => {
                if rs != Shape::Scalar {
                    return self.error(mismatch(
                        format!("division by a non-scalar: {ls} / {rs}"),
                        "expected a scalar divisor",
                    ));
                }
                (BinOp::Div, ls)
            }
        };
        node(M::Binary(model_op, Box::new(l), Box::new(r)), shape, span)
    }

    fn pow(&mut self, base: Expr, exponent: &ast::Expr, span: Span) -> Option<Expr> {
        if base.shape != Shape::Scalar {
            let shape = base.shape;
            return self.error(
                Diagnostic::new(base.span, format!("power of a non-scalar ({shape})"))
                    .label(format!("this is {shape}"))
                    .note("`^` raises a scalar to an integer power"),
            );
        }
        let n = match integer(exponent).or_else(|| self.constant_scalar(exponent)) {
            Some(v) if v.fract() == 0.0 && v.abs() <= MAX_EXPONENT as f64 => v as i32,
            Some(v) if v.fract() == 0.0 => {
                return self.error(
                    Diagnostic::new(exponent.span, "exponent too large")
                        .label(format!("{v}, expected at most {MAX_EXPONENT} in magnitude"))
                        .note("see the limits in docs/spec-language.md"),
                )
            }
            _ => {
                return self.error(
                    Diagnostic::new(exponent.span, "the exponent must be a constant integer")
                        .label("expected an integer like `2` or `-1`")
                        .note("use `sqrt()` or `exp()`/`ln()` for other powers"),
                )
            }
        };
        node(M::Pow(Box::new(base), n), Shape::Scalar, span)
    }

    /// The value of a scalar constant expression, reporting nothing.
    fn constant_scalar(&self, e: &ast::Expr) -> Option<f64> {
        let scope = Scope {
            names: self.scope.names,
            locals: &[],
            broken_locals: &[],
            constant: true,
        };
        let typed = scope.typed(e, &mut Vec::new())?;
        let value = super::consts::eval(&typed)?;
        let v = value.data.first().copied()?;
        (value.shape == Shape::Scalar).then_some(v)
    }

    fn index(&mut self, inner: Expr, indices: &[ast::IndexArg], span: Span) -> Option<Expr> {
        let shape = inner.shape;
        let out_of_range = |i: &ast::IndexArg, n: usize, what: &str| {
            Diagnostic::new(
                i.span,
                format!("index {} is out of range for {shape}", i.value),
            )
            .label(format!(
                "expected a {what} index from 0 to {}",
                n.saturating_sub(1)
            ))
        };
        match (shape, indices) {
            (Shape::Scalar, _) => self.error(
                Diagnostic::new(inner.span, "cannot index a scalar").label("this is a scalar"),
            ),
            // `m[i][j]`: a row of a matrix indexed again is one element.
            (Shape::Vector(n), [j]) => {
                if j.value >= n {
                    return self.error(out_of_range(j, n, "vector"));
                }
                match inner.kind {
                    M::Index(m, i) if matches!(m.shape, Shape::Matrix(..)) => {
                        node(M::Index2(m, i, j.value), Shape::Scalar, span)
                    }
                    kind => {
                        let inner = Expr { kind, ..inner };
                        node(M::Index(Box::new(inner), j.value), Shape::Scalar, span)
                    }
                }
            }
            (Shape::Matrix(r, c), [i]) => {
                if i.value >= r {
                    return self.error(out_of_range(i, r, "row"));
                }
                node(M::Index(Box::new(inner), i.value), Shape::Vector(c), span)
            }
            (Shape::Matrix(r, c), [i, j]) => {
                if i.value >= r {
                    return self.error(out_of_range(i, r, "row"));
                }
                if j.value >= c {
                    return self.error(out_of_range(j, c, "column"));
                }
                node(
                    M::Index2(Box::new(inner), i.value, j.value),
                    Shape::Scalar,
                    span,
                )
            }
            (_, extra) => {
                let at = extra.get(1).map_or(span, |i| i.span);
                self.error(
                    Diagnostic::new(at, format!("too many indices for {shape}"))
                        .label("unexpected index")
                        .note(
                            "a vector takes one index `v[i]`; a matrix `m[i]` (a row) or `m[i, j]`",
                        ),
                )
            }
        }
    }

    fn call(&mut self, f: &Name, args: Option<Vec<Expr>>, span: Span) -> Option<Expr> {
        let Some(b) = builtin(&f.text) else {
            let is_value = self.scope.names.get(&f.text).is_some()
                || self.scope.locals.iter().any(|l| l.name == f.text);
            let mut d = Diagnostic::new(f.span, format!("unknown function `{}`", f.text));
            d = if is_value {
                d.label(format!("`{}` is not a function", f.text))
            } else {
                d.label("not a built-in function")
            };
            let names: Vec<&str> = BUILTINS.iter().map(|b| b.name()).collect();
            d = match suggest(&f.text, names.iter().copied()) {
                Some(s) => d.note(format!("did you mean `{s}`?")),
                None => d.note(format!("expected one of: {}", names.join(", "))),
            };
            return self.error(d);
        };
        let args = args?;
        let (arity, signature) = signature(b);
        if args.len() != arity {
            let plural = if arity == 1 { "argument" } else { "arguments" };
            return self.error(
                Diagnostic::new(
                    span,
                    format!(
                        "`{}` takes {arity} {plural}, found {}",
                        b.name(),
                        args.len()
                    ),
                )
                .label(format!("expected `{signature}`")),
            );
        }
        let shapes: Vec<Shape> = args.iter().map(|a| a.shape).collect();
        match result_shape(b, &shapes) {
            Some(shape) => node(M::Call(b, args), shape, span),
            None => {
                let found: Vec<String> = shapes.iter().map(Shape::to_string).collect();
                let mut d = Diagnostic::new(span, format!("wrong argument for `{}`", b.name()))
                    .label(format!("expected `{signature}`"));
                for a in &args {
                    d = d.secondary(a.span, format!("this is {}", a.shape));
                }
                self.error(d.note(format!("found `{}({})`", b.name(), found.join(", "))))
            }
        }
    }

    fn literal(&mut self, elements: Vec<Expr>, span: Span) -> Option<Expr> {
        let first = elements.first()?.shape;
        let shape = match first {
            Shape::Scalar => Shape::Vector(elements.len()),
            Shape::Vector(n) => Shape::Matrix(elements.len(), n),
            Shape::Matrix(..) => {
                return self.error(
                    Diagnostic::new(elements[0].span, "a literal element cannot be a matrix")
                        .label("this is a matrix")
                        .note("literals hold scalars (a vector) or equal-length vectors (the rows of a matrix)"),
                )
            }
        };
        if let Some(bad) = elements.iter().find(|e| e.shape != first) {
            let (found, expected) = (bad.shape, first);
            return self.error(
                Diagnostic::new(bad.span, "ragged literal")
                    .label(format!(
                        "this is {found}, expected {expected} like the first element"
                    ))
                    .secondary(elements[0].span, format!("first element is {expected}")),
            );
        }
        node(M::Literal(elements), shape, span)
    }
}

/// The shape of `l * r`, or why there is none.
fn product(l: Shape, r: Shape) -> Result<Shape, &'static str> {
    match (l, r) {
        (Shape::Scalar, s) | (s, Shape::Scalar) => Ok(s),
        (Shape::Matrix(n, m), Shape::Vector(k)) if m == k => Ok(Shape::Vector(n)),
        (Shape::Matrix(n, m), Shape::Matrix(k, p)) if m == k => Ok(Shape::Matrix(n, p)),
        (Shape::Matrix(..), _) => {
            Err("the matrix's column count must equal the right operand's row count")
        }
        (Shape::Vector(_), Shape::Vector(_)) => {
            Err("a product of two vectors is undefined: use dot() or cross()")
        }
        (Shape::Vector(_), Shape::Matrix(..)) => {
            Err("vectors are columns: a vector times a matrix is undefined")
        }
    }
}

/// Number of arguments and a readable signature.
fn signature(b: Builtin) -> (usize, &'static str) {
    match b {
        Builtin::Dcm => (1, "dcm(quat) -> mat3x3"),
        Builtin::Omega => (1, "omega(vec3) -> mat4x4"),
        Builtin::Skew => (1, "skew(vec3) -> mat3x3"),
        Builtin::Dot => (2, "dot(vecN, vecN) -> scalar"),
        Builtin::Cross => (2, "cross(vec3, vec3) -> vec3"),
        Builtin::Norm => (1, "norm(vecN) -> scalar"),
        Builtin::Transpose => (1, "transpose(matNxM) -> matMxN"),
        Builtin::Sqrt => (1, "sqrt(scalar) -> scalar"),
        Builtin::Sin => (1, "sin(scalar) -> scalar"),
        Builtin::Cos => (1, "cos(scalar) -> scalar"),
        Builtin::Tan => (1, "tan(scalar) -> scalar"),
        Builtin::Exp => (1, "exp(scalar) -> scalar"),
        Builtin::Ln => (1, "ln(scalar) -> scalar"),
    }
}

fn result_shape(b: Builtin, args: &[Shape]) -> Option<Shape> {
    use Shape::{Matrix, Scalar, Vector};
    match (b, args) {
        (Builtin::Dcm, [Vector(4)]) => Some(Matrix(3, 3)),
        (Builtin::Omega, [Vector(3)]) => Some(Matrix(4, 4)),
        (Builtin::Skew, [Vector(3)]) => Some(Matrix(3, 3)),
        (Builtin::Dot, [Vector(n), Vector(m)]) if n == m => Some(Scalar),
        (Builtin::Cross, [Vector(3), Vector(3)]) => Some(Vector(3)),
        (Builtin::Norm, [Vector(_)]) => Some(Scalar),
        (Builtin::Transpose, [Matrix(r, c)]) => Some(Matrix(*c, *r)),
        (
            Builtin::Sqrt | Builtin::Sin | Builtin::Cos | Builtin::Tan | Builtin::Exp | Builtin::Ln,
            [Scalar],
        ) => Some(Scalar),
        _ => None,
    }
}

/// The value of an exponent written as an (optionally negated) number.
fn integer(e: &ast::Expr) -> Option<f64> {
    match &e.kind {
        A::Num(v) => Some(*v),
        A::Neg(inner) => integer(inner).map(|v| -v),
        _ => None,
    }
}
