//! The constant evaluator and operator precedence, table-driven: each constant is
//! written as a parameter default and read back from the checked model; the expected
//! values are computed by hand (or with Rust's own `f64` functions).

use estimator_spec::ast::{BinOp, ExprKind, ItemKind};

/// The default value of `param p: <ty> = <expr>;`.
fn value(ty: &str, expr: &str) -> Vec<f64> {
    let source = format!(
        "estimator t; period Te = 0.1; state x: scalar;\n\
         param p: {ty} = {expr};\n\
         measurement m: scalar {{ model = x; variance = 1; }}\n"
    );
    match estimator_spec::parse_str("c.est", &source) {
        Ok(e) => e.params[0].default.clone(),
        Err(d) => panic!("`{expr}` rejected:\n{d}"),
    }
}

fn close(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() <= 1e-12 * (1.0 + y.abs()))
}

#[test]
fn scalar_constants() {
    let pi = std::f64::consts::PI;
    let table: &[(&str, f64)] = &[
        ("1", 1.0),
        ("2.5e-3", 2.5e-3),
        ("1 + 2 * 3", 7.0),
        ("(1 + 2) * 3", 9.0),
        ("10 - 3 - 2", 5.0),
        ("64 / 4 / 2", 8.0),
        ("-2^2", -4.0),
        ("(-2)^2", 4.0),
        ("2^3^2", 512.0),
        ("2^-1", 0.5),
        ("2^(-2)", 0.25),
        ("- -3", 3.0),
        ("2 * -3", -6.0),
        ("pi", pi),
        ("cos(pi)", -1.0),
        ("sin(pi / 6)", 0.5),
        ("tan(pi / 4)", 1.0),
        ("sqrt(16)", 4.0),
        ("exp(0)", 1.0),
        ("ln(exp(2))", 2.0),
        ("norm([3, 4])", 5.0),
        ("dot([1, 2, 3], [4, 5, 6])", 32.0),
        ("[1, 2, 3][2]", 3.0),
        ("[[1, 2], [3, 4]][1][0]", 3.0),
        ("[[1, 2], [3, 4]][0, 1]", 2.0),
    ];
    for (expr, expected) in table {
        let got = value("scalar", expr);
        assert!(
            close(&got, &[*expected]),
            "`{expr}` = {got:?}, expected {expected}"
        );
    }
}

#[test]
fn shaped_constants() {
    let dip = 63f64.to_radians();
    let table: &[(&str, &str, &[f64])] = &[
        (
            "vec3",
            "[cos(63 * pi / 180), 0, sin(63 * pi / 180)]",
            &[dip.cos(), 0.0, dip.sin()],
        ),
        ("vec3", "2 * [1, 2, 3] - [1, 1, 1]", &[1.0, 3.0, 5.0]),
        ("vec3", "[2, 4, 6] / 2", &[1.0, 2.0, 3.0]),
        ("vec3", "cross([1, 0, 0], [0, 1, 0])", &[0.0, 0.0, 1.0]),
        ("vec2", "[[1, 2], [3, 4]] * [1, 1]", &[3.0, 7.0]),
        (
            "mat2",
            "[[1, 2], [3, 4]] * [[0, 1], [1, 0]]",
            &[2.0, 1.0, 4.0, 3.0],
        ),
        (
            "mat2x3",
            "transpose([[1, 2], [3, 4], [5, 6]])",
            &[1.0, 3.0, 5.0, 2.0, 4.0, 6.0],
        ),
        ("vec2", "[[1, 2], [3, 4]][1]", &[3.0, 4.0]),
        (
            "mat3",
            "skew([1, 2, 3])",
            &[0.0, -3.0, 2.0, 3.0, 0.0, -1.0, -2.0, 1.0, 0.0],
        ),
        // C(q) of a 90° rotation about z (q = [cos 45°, 0, 0, sin 45°]): MODEL.md's formula.
        (
            "mat3",
            "dcm([sqrt(2) / 2, 0, 0, sqrt(2) / 2])",
            &[0.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        ),
        (
            "mat4",
            "omega([1, 2, 3])",
            &[
                0.0, -1.0, -2.0, -3.0, 1.0, 0.0, 3.0, -2.0, 2.0, -3.0, 0.0, 1.0, 3.0, 2.0, -1.0,
                0.0,
            ],
        ),
        ("quat", "[1, 0, 0, 0]", &[1.0, 0.0, 0.0, 0.0]),
    ];
    for (ty, expr, expected) in table {
        let got = value(ty, expr);
        assert!(
            close(&got, expected),
            "`{expr}` = {got:?}, expected {expected:?}"
        );
    }
}

/// The tree of the `model` expression of a one-measurement spec.
fn model_tree(model: &str) -> estimator_spec::ast::Expr {
    let source = format!("measurement m: scalar {{ model = {model}; }}");
    let mut diags = Vec::new();
    let file = estimator_spec::parse::parse_file(&source, &mut diags);
    assert!(diags.is_empty(), "{diags:?}");
    let ItemKind::Measurement { body, .. } = &file.items[0].kind else {
        panic!("not a measurement");
    };
    match &body.stmts[0] {
        estimator_spec::ast::Stmt::Assign { value, .. } => value.clone(),
        other => panic!("{other:?}"),
    }
}

/// A compact prefix form of a tree: `(- (^ x 2))`.
fn sexpr(e: &estimator_spec::ast::Expr) -> String {
    match &e.kind {
        ExprKind::Num(v) => v.to_string(),
        ExprKind::Name(n) => n.text.clone(),
        ExprKind::Neg(a) => format!("(neg {})", sexpr(a)),
        ExprKind::Binary { op, lhs, rhs, .. } => {
            let s = match op {
                BinOp::Add => "+",
                BinOp::Sub => "-",
                BinOp::Mul => "*",
                BinOp::Div => "/",
            };
            format!("({s} {} {})", sexpr(lhs), sexpr(rhs))
        }
        ExprKind::Pow(a, b) => format!("(^ {} {})", sexpr(a), sexpr(b)),
        ExprKind::Index(a, i) => {
            let i: Vec<String> = i.iter().map(|i| i.value.to_string()).collect();
            format!("(idx {} {})", sexpr(a), i.join(" "))
        }
        ExprKind::Call(f, args) => {
            let a: Vec<String> = args.iter().map(sexpr).collect();
            format!("({} {})", f.text, a.join(" "))
        }
        ExprKind::Literal(items) => {
            let a: Vec<String> = items.iter().map(sexpr).collect();
            format!("[{}]", a.join(" "))
        }
    }
}

#[test]
fn precedence_and_associativity() {
    let table = [
        ("-x^2", "(neg (^ x 2))"),
        ("a - b - c", "(- (- a b) c)"),
        ("a / b / c", "(/ (/ a b) c)"),
        ("a + b * c", "(+ a (* b c))"),
        ("a * b + c", "(+ (* a b) c)"),
        ("-a * b", "(* (neg a) b)"),
        ("a^b^c", "(^ a (^ b c))"),
        ("x^-1", "(^ x (neg 1))"),
        ("x^(-2)", "(^ x (neg 2))"),
        ("v[0]^2", "(^ (idx v 0) 2)"),
        ("m[1][2]", "(idx (idx m 1) 2)"),
        ("m[1, 2]", "(idx m 1 2)"),
        ("Te / 2 * omega(w) * q", "(* (* (/ Te 2) (omega w)) q)"),
        ("[a, -b, (c + d)]", "[a (neg b) (+ c d)]"),
    ];
    for (source, expected) in table {
        assert_eq!(sexpr(&model_tree(source)), expected, "{source}");
    }
}

#[test]
fn spans_cover_the_source_text() {
    let source = "measurement m: scalar { model = a + (b * c); }";
    let e = model_tree("a + (b * c)");
    assert_eq!(&source[e.span.start..e.span.end], "a + (b * c)");
    let ExprKind::Binary { rhs, op_span, .. } = &e.kind else {
        panic!()
    };
    assert_eq!(&source[rhs.span.start..rhs.span.end], "(b * c)");
    assert_eq!(&source[op_span.start..op_span.end], "+");
}
