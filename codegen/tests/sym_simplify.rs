//! Table-driven tests of the construction-time simplification rules, the derivative's
//! structural zeros, and infix printing.

use codegen::sym::{Func, Graph, Node};

struct Syms {
    x: codegen::sym::ExprId,
    y: codegen::sym::ExprId,
    z: codegen::sym::ExprId,
}

fn setup() -> (Graph, Syms) {
    let mut g = Graph::new();
    let x = g.symbol("x");
    let y = g.symbol("y");
    let z = g.symbol("z");
    (g, Syms { x, y, z })
}

type Build = fn(&mut Graph, &Syms) -> codegen::sym::ExprId;

/// Each rule: a name, the expression as built, and an independently built expected form;
/// hash-consing makes "same canonical form" the same id.
#[test]
fn rules_give_the_canonical_node() {
    let cases: &[(&str, Build, Build)] = &[
        ("x - x = 0", |g, s| g.sub(s.x, s.x), |g, _| g.zero()),
        (
            "x * 0 = 0",
            |g, s| {
                let z = g.zero();
                g.mul(s.x, z)
            },
            |g, _| g.zero(),
        ),
        (
            "x * 1 = x",
            |g, s| {
                let o = g.one();
                g.mul(s.x, o)
            },
            |_, s| s.x,
        ),
        (
            "x + 0 = x",
            |g, s| {
                let z = g.zero();
                g.add(s.x, z)
            },
            |_, s| s.x,
        ),
        (
            "2x + 3x = 5x",
            |g, s| {
                let a = g.scale(s.x, 2.0);
                let b = g.scale(s.x, 3.0);
                g.add(a, b)
            },
            |g, s| g.scale(s.x, 5.0),
        ),
        (
            "a*b + b*a = 2ab",
            |g, s| {
                let a = g.mul(s.x, s.y);
                let b = g.mul(s.y, s.x);
                g.add(a, b)
            },
            |g, s| {
                let p = g.mul(s.x, s.y);
                g.scale(p, 2.0)
            },
        ),
        (
            "x*x*x^-1 = x",
            |g, s| {
                let xx = g.mul(s.x, s.x);
                let inv = g.powi(s.x, -1);
                g.mul(xx, inv)
            },
            |_, s| s.x,
        ),
        ("x*x = x^2", |g, s| g.mul(s.x, s.x), |g, s| g.powi(s.x, 2)),
        (
            "(x^2)^3 = x^6",
            |g, s| {
                let p = g.powi(s.x, 2);
                g.powi(p, 3)
            },
            |g, s| g.powi(s.x, 6),
        ),
        ("x^0 = 1", |g, s| g.powi(s.x, 0), |g, _| g.one()),
        ("x / x = 1", |g, s| g.div(s.x, s.x), |g, _| g.one()),
        (
            "--x = x",
            |g, s| {
                let n = g.neg(s.x);
                g.neg(n)
            },
            |_, s| s.x,
        ),
        (
            "-(x - y) = y - x",
            |g, s| {
                let d = g.sub(s.x, s.y);
                g.neg(d)
            },
            |g, s| g.sub(s.y, s.x),
        ),
        (
            "(x + y) + z = x + (y + z)",
            |g, s| {
                let a = g.add(s.x, s.y);
                g.add(a, s.z)
            },
            |g, s| {
                let a = g.add(s.y, s.z);
                g.add(s.x, a)
            },
        ),
        (
            "(x*y)*z = x*(y*z)",
            |g, s| {
                let a = g.mul(s.x, s.y);
                g.mul(a, s.z)
            },
            |g, s| {
                let a = g.mul(s.y, s.z);
                g.mul(s.x, a)
            },
        ),
        (
            "sum of terms = nested adds",
            |g, s| g.sum(&[s.x, s.y, s.z, s.x]),
            |g, s| {
                let a = g.scale(s.x, 2.0);
                let b = g.add(a, s.y);
                g.add(b, s.z)
            },
        ),
        (
            "(2x)*(3y) = 6xy",
            |g, s| {
                let a = g.scale(s.x, 2.0);
                let b = g.scale(s.y, 3.0);
                g.mul(a, b)
            },
            |g, s| {
                let p = g.mul(s.x, s.y);
                g.scale(p, 6.0)
            },
        ),
        (
            "2*(x + y) - 2x = 2y",
            |g, s| {
                let a = g.add(s.x, s.y);
                let two = g.constant(2.0);
                let b = g.mul(two, a);
                let c = g.scale(s.x, 2.0);
                g.sub(b, c)
            },
            |g, s| g.scale(s.y, 2.0),
        ),
        (
            "3 + 4 = 7",
            |g, _| {
                let a = g.constant(3.0);
                let b = g.constant(4.0);
                g.add(a, b)
            },
            |g, _| g.constant(7.0),
        ),
        (
            "6 / 4 = 1.5",
            |g, _| {
                let a = g.constant(6.0);
                let b = g.constant(4.0);
                g.div(a, b)
            },
            |g, _| g.constant(1.5),
        ),
        (
            "cos(0) = 1",
            |g, _| {
                let z = g.zero();
                g.cos(z)
            },
            |g, _| g.one(),
        ),
        (
            "(x + 1) - 1 = x",
            |g, s| {
                let o = g.one();
                let a = g.add(s.x, o);
                g.sub(a, o)
            },
            |_, s| s.x,
        ),
        (
            "x*y/(y*x) = 1",
            |g, s| {
                let a = g.mul(s.x, s.y);
                let b = g.mul(s.y, s.x);
                g.div(a, b)
            },
            |g, _| g.one(),
        ),
    ];
    for (name, build, expected) in cases {
        let (mut g, s) = setup();
        let got = build(&mut g, &s);
        let want = expected(&mut g, &s);
        assert_eq!(
            got,
            want,
            "{name}: got {}, want {}",
            g.to_infix(got),
            g.to_infix(want)
        );
    }
}

#[test]
fn zero_results_are_the_zero_node() {
    let (mut g, s) = setup();
    let a = g.sub(s.x, s.x);
    assert!(g.is_zero(a));
    assert_eq!(g.node(a), g.node(g.clone().zero()));
    let z = g.zero();
    let b = g.mul(s.y, z);
    assert!(g.is_zero(b));
}

#[test]
fn functions_of_invalid_constants_stay_symbolic() {
    let (mut g, _) = setup();
    let m1 = g.constant(-1.0);
    let l = g.ln(m1);
    assert!(matches!(g.node(l), Node::Func(Func::Ln, _)));
    assert_eq!(g.as_const(l), None);
}

/// Derivatives with a known closed form, compared by canonical node.
#[test]
fn derivatives_give_the_canonical_node() {
    let cases: &[(&str, Build, Build)] = &[
        (
            "d(x*y)/dz = 0",
            |g, s| {
                let e = g.mul(s.x, s.y);
                let z = g.symbol_id(s.z).unwrap();
                g.diff(e, z)
            },
            |g, _| g.zero(),
        ),
        (
            "d(x*y)/dx = y",
            |g, s| {
                let e = g.mul(s.x, s.y);
                let x = g.symbol_id(s.x).unwrap();
                g.diff(e, x)
            },
            |_, s| s.y,
        ),
        (
            "d(x^3)/dx = 3x^2",
            |g, s| {
                let e = g.powi(s.x, 3);
                let x = g.symbol_id(s.x).unwrap();
                g.diff(e, x)
            },
            |g, s| {
                let p = g.powi(s.x, 2);
                g.scale(p, 3.0)
            },
        ),
        (
            "d(sin x)/dx = cos x",
            |g, s| {
                let e = g.sin(s.x);
                let x = g.symbol_id(s.x).unwrap();
                g.diff(e, x)
            },
            |g, s| g.cos(s.x),
        ),
        (
            "d(cos y)/dx = 0",
            |g, s| {
                let e = g.cos(s.y);
                let x = g.symbol_id(s.x).unwrap();
                g.diff(e, x)
            },
            |g, _| g.zero(),
        ),
        (
            "d(ln x)/dx = 1/x",
            |g, s| {
                let e = g.ln(s.x);
                let x = g.symbol_id(s.x).unwrap();
                g.diff(e, x)
            },
            |g, s| g.powi(s.x, -1),
        ),
        (
            "d(exp(2x))/dx = 2 exp(2x)",
            |g, s| {
                let a = g.scale(s.x, 2.0);
                let e = g.exp(a);
                let x = g.symbol_id(s.x).unwrap();
                g.diff(e, x)
            },
            |g, s| {
                let a = g.scale(s.x, 2.0);
                let e = g.exp(a);
                g.scale(e, 2.0)
            },
        ),
        (
            "d(x/y)/dy = -x/y^2",
            |g, s| {
                let e = g.div(s.x, s.y);
                let y = g.symbol_id(s.y).unwrap();
                g.diff(e, y)
            },
            |g, s| {
                let p = g.powi(s.y, -2);
                let q = g.mul(s.x, p);
                g.neg(q)
            },
        ),
        (
            "d(x - x*1)/dx = 0",
            |g, s| {
                let o = g.one();
                let a = g.mul(s.x, o);
                let e = g.sub(s.x, a);
                let x = g.symbol_id(s.x).unwrap();
                g.diff(e, x)
            },
            |g, _| g.zero(),
        ),
    ];
    for (name, build, expected) in cases {
        let (mut g, s) = setup();
        let got = build(&mut g, &s);
        let want = expected(&mut g, &s);
        assert_eq!(
            got,
            want,
            "{name}: got {}, want {}",
            g.to_infix(got),
            g.to_infix(want)
        );
    }
}

#[test]
fn depends_on_lists_free_symbols_sorted() {
    let (mut g, s) = setup();
    let a = g.mul(s.z, s.x);
    let b = g.sin(a);
    let ids: Vec<usize> = g.depends_on(b).iter().map(|i| i.index()).collect();
    assert_eq!(ids, vec![0, 2]);
    let c = g.sub(s.y, s.y);
    assert!(g.depends_on(c).is_empty());
}

#[test]
fn substitute_rebuilds_canonically() {
    let (mut g, s) = setup();
    let e = g.sub(s.x, s.y); // x - y
    let y = g.symbol_id(s.y).unwrap();
    let r = g.substitute(e, &[(y, s.x)]);
    assert!(g.is_zero(r));
    let sq = g.mul(s.z, s.z);
    let x = g.symbol_id(s.x).unwrap();
    let r2 = g.substitute(e, &[(x, sq)]);
    let want = g.powi(s.z, 2);
    let want = g.sub(want, s.y);
    assert_eq!(r2, want);
}

/// Infix text of known expressions. The expected strings are written by hand from the
/// printing rules in `sym::print`.
#[test]
fn infix_text() {
    let cases: &[(Build, &str)] = &[
        (|g, s| g.sub(s.x, s.y), "x - y"),
        (
            |g, s| {
                let a = g.scale(s.y, -2.0);
                let o = g.one();
                let b = g.sub(a, o);
                g.add(b, s.x)
            },
            "x - 2*y - 1",
        ),
        (
            |g, s| {
                let a = g.add(s.x, s.y);
                g.mul(a, s.z)
            },
            "z*(x + y)",
        ), // factors in id order: z was created before x + y
        (
            |g, s| {
                let a = g.add(s.x, s.y);
                g.powi(a, 2)
            },
            "(x + y)^2",
        ),
        (
            |g, s| {
                let p = g.mul(s.y, s.z);
                g.div(s.x, p)
            },
            "x/(y*z)",
        ),
        (|g, s| g.powi(s.x, -2), "1/x^2"),
        (
            |g, s| {
                let a = g.add(s.y, s.z);
                g.div(s.x, a)
            },
            "x/(y + z)",
        ),
        (
            |g, s| {
                let a = g.mul(s.x, s.y);
                g.neg(a)
            },
            "-x*y",
        ),
        (
            |g, s| {
                let a = g.scale(s.x, 0.5);
                g.sin(a)
            },
            "sin(0.5*x)",
        ),
        (
            |g, s| {
                let a = g.powi(s.x, 2);
                let b = g.scale(a, 3.0);
                g.div(b, s.y)
            },
            "3*x^2/y",
        ),
    ];
    for (build, want) in cases {
        let (mut g, s) = setup();
        let e = build(&mut g, &s);
        assert_eq!(g.to_infix(e), *want);
    }
}

/// Ids from another graph are a caller error, but must not panic: they read as `NaN`.
#[test]
fn foreign_ids_do_not_panic() {
    let mut big = Graph::new();
    let syms: Vec<_> = (0..20).map(|i| big.symbol(&format!("s{i}"))).collect();
    let foreign = big.product(&syms);
    let (mut g, s) = setup();
    let e = g.sin(foreign);
    let f = g.add(e, s.x);
    assert!(g.eval(f, &[1.0, 2.0, 3.0]).is_nan());
    let x = g.symbol_id(s.x).unwrap();
    let d = g.diff(f, x);
    assert_eq!(g.eval(d, &[1.0, 2.0, 3.0]), 1.0);
    let p = codegen::sym::cse(&g, &[f, foreign]);
    assert!(p.eval(&[1.0, 2.0, 3.0]).iter().all(|v| v.is_nan()));
    assert!(!g.to_infix(f).is_empty());
}
