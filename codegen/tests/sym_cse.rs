//! Operation counts and text of small CSE programs whose cost is known by hand, and
//! determinism of graph building and CSE.

use codegen::sym::{cse, ExprId, Graph, OpCount};

struct S {
    a: ExprId,
    b: ExprId,
    c: ExprId,
    d: ExprId,
}

fn setup() -> (Graph, S) {
    let mut g = Graph::new();
    let a = g.symbol("a");
    let b = g.symbol("b");
    let c = g.symbol("c");
    let d = g.symbol("d");
    (g, S { a, b, c, d })
}

fn count(add: usize, mul: usize, div: usize, neg: usize) -> OpCount {
    OpCount {
        add,
        mul,
        div,
        neg,
        ..OpCount::default()
    }
}

type Roots = fn(&mut Graph, &S) -> Vec<ExprId>;

/// Each case: a description, the roots, the expected count (worked out from the lowering
/// rules in `sym::cse`, as noted).
#[test]
fn op_counts_of_known_programs() {
    let cases: &[(&str, Roots, OpCount)] = &[
        (
            "a*b + a*c: two products, one add",
            |g, s| {
                let x = g.mul(s.a, s.b);
                let y = g.mul(s.a, s.c);
                vec![g.add(x, y)]
            },
            count(1, 2, 0, 0),
        ),
        (
            "sin(a*b), cos(a*b): shared product once",
            |g, s| {
                let x = g.mul(s.a, s.b);
                vec![g.sin(x), g.cos(x)]
            },
            OpCount {
                mul: 1,
                trig: 2,
                ..OpCount::default()
            },
        ),
        (
            "a^-2 = 1/(a*a)",
            |g, s| vec![g.powi(s.a, -2)],
            count(0, 1, 1, 0),
        ),
        (
            "a^3 = a*(a*a)",
            |g, s| vec![g.powi(s.a, 3)],
            count(0, 2, 0, 0),
        ),
        (
            "a^4 = (a*a)*(a*a)",
            |g, s| vec![g.powi(s.a, 4)],
            count(0, 2, 0, 0),
        ),
        (
            "a^5 = a*((a*a)*(a*a))",
            |g, s| vec![g.powi(s.a, 5)],
            count(0, 3, 0, 0),
        ),
        (
            "a*b/c",
            |g, s| {
                let x = g.mul(s.a, s.b);
                vec![g.div(x, s.c)]
            },
            count(0, 1, 1, 0),
        ),
        (
            "-(a*b): product then negation",
            |g, s| {
                let x = g.mul(s.a, s.b);
                vec![g.neg(x)]
            },
            count(0, 1, 0, 1),
        ),
        (
            "a - b: one subtraction",
            |g, s| vec![g.sub(s.a, s.b)],
            count(1, 0, 0, 0),
        ),
        (
            "-a - b = -(a + b)",
            |g, s| {
                let x = g.neg(s.a);
                vec![g.sub(x, s.b)]
            },
            count(1, 0, 0, 1),
        ),
        (
            "2a - 2b = 2*(a - b)",
            |g, s| {
                let x = g.scale(s.a, 2.0);
                let y = g.scale(s.b, 2.0);
                vec![g.sub(x, y)]
            },
            count(1, 1, 0, 0),
        ),
        (
            "2*(a + b) stays one mul",
            |g, s| {
                let x = g.add(s.a, s.b);
                vec![g.scale(x, 2.0)]
            },
            count(1, 1, 0, 0),
        ),
        (
            "2a + 3b",
            |g, s| {
                let x = g.scale(s.a, 2.0);
                let y = g.scale(s.b, 3.0);
                vec![g.add(x, y)]
            },
            count(1, 2, 0, 0),
        ),
        (
            "a + 1",
            |g, s| {
                let o = g.one();
                vec![g.add(s.a, o)]
            },
            count(1, 0, 0, 0),
        ),
        (
            "-1/a: numerator -1, no negation",
            |g, s| {
                let x = g.powi(s.a, -1);
                vec![g.neg(x)]
            },
            count(0, 0, 1, 0),
        ),
        (
            "a^2 and a^-2 share a*a",
            |g, s| vec![g.powi(s.a, 2), g.powi(s.a, -2)],
            count(0, 1, 1, 0),
        ),
        (
            "2abc and 2abd share the prefix 2*a*b (the coefficient is a shared factor)",
            |g, s| {
                let x = g.product(&[s.a, s.b, s.c]);
                let y = g.product(&[s.a, s.b, s.d]);
                vec![g.scale(x, 2.0), g.scale(y, 2.0)]
            },
            count(0, 4, 0, 0),
        ),
        (
            "a/c and b/c: one reciprocal 1/c, two muls",
            |g, s| vec![g.div(s.a, s.c), g.div(s.b, s.c)],
            count(0, 2, 1, 0),
        ),
        (
            "a*b/c and a*d/c: 1/c first, prefix (1/c)*a shared",
            |g, s| {
                let x = g.mul(s.a, s.b);
                let y = g.mul(s.a, s.d);
                vec![g.div(x, s.c), g.div(y, s.c)]
            },
            count(0, 3, 1, 0),
        ),
        (
            "roots that are symbols and constants cost nothing",
            |g, s| vec![s.a, g.constant(3.0)],
            count(0, 0, 0, 0),
        ),
        (
            "sqrt, exp, ln",
            |g, s| {
                let x = g.sqrt(s.a);
                let y = g.exp(s.b);
                vec![g.ln(x), y]
            },
            OpCount {
                sqrt: 1,
                explog: 2,
                ..OpCount::default()
            },
        ),
    ];
    let env = [0.7, -1.3, 2.1, 0.4];
    for (name, roots, want) in cases {
        let (mut g, s) = setup();
        let roots = roots(&mut g, &s);
        let p = cse(&g, &roots);
        assert_eq!(
            p.op_count(),
            *want,
            "{name}:\n{}",
            p.to_infix_lines(&g).join("\n")
        );
        assert_eq!(
            p.op_count().total(),
            p.temps.len(),
            "{name}: one op per instruction"
        );
        let got = p.eval(&env);
        let exact = g.eval_many(&roots, &env);
        for (x, y) in got.iter().zip(&exact) {
            assert!(
                (x - y).abs() <= 1e-12 * y.abs().max(1.0),
                "{name}: {x} vs {y}"
            );
        }
    }
}

#[test]
fn program_text() {
    let (mut g, s) = setup();
    let x = g.mul(s.a, s.b);
    let y = g.sub(x, s.c);
    let z = g.div(s.d, x);
    let p = cse(&g, &[y, z]);
    // a*b once, the subtraction, the division; outputs name the temps.
    let want = [
        "t0 = a * b",
        "t1 = t0 - c",
        "t2 = d / t0",
        "out0 = t1",
        "out1 = t2",
    ];
    assert_eq!(p.to_infix_lines(&g), want);
    assert_eq!(p.use_counts(), vec![2, 1, 1]);
}

#[test]
fn op_count_display_and_arithmetic() {
    let a = OpCount {
        mul: 12,
        add: 14,
        div: 1,
        ..OpCount::default()
    };
    assert_eq!(a.to_string(), "12 mul, 14 add, 1 div");
    assert_eq!(OpCount::default().to_string(), "0 ops");
    let b = OpCount {
        trig: 2,
        neg: 1,
        ..OpCount::default()
    };
    let mut c = a + b;
    assert_eq!(c.total(), 30);
    c += b;
    assert_eq!(c.to_string(), "12 mul, 14 add, 1 div, 2 neg, 4 trig");
}

fn build(g: &mut Graph) -> Vec<ExprId> {
    let q: Vec<ExprId> = (0..4).map(|i| g.symbol(&format!("q{i}"))).collect();
    let w: Vec<ExprId> = (0..3).map(|i| g.symbol(&format!("w{i}"))).collect();
    let mut out = Vec::new();
    for i in 0..4 {
        let t1 = g.mul(w[i % 3], q[(i + 1) % 4]);
        let t2 = g.mul(w[(i + 1) % 3], q[(i + 2) % 4]);
        let s = g.sub(t1, t2);
        let h = g.scale(s, 0.02);
        let e = g.add(q[i], h);
        let sq = g.powi(e, 2);
        let c = g.cos(sq);
        out.push(g.div(c, q[3 - i]));
    }
    let syms: Vec<_> = q.iter().map(|&e| g.symbol_id(e).unwrap()).collect();
    let mut ds = Vec::new();
    for &o in &out {
        for &s in &syms {
            ds.push(g.diff(o, s));
        }
    }
    out.extend(ds);
    out
}

#[test]
fn building_twice_is_identical() {
    let mut g1 = Graph::new();
    let mut g2 = Graph::new();
    let r1 = build(&mut g1);
    let r2 = build(&mut g2);
    assert_eq!(r1, r2);
    let t1: Vec<String> = r1.iter().map(|&e| g1.to_infix(e)).collect();
    let t2: Vec<String> = r2.iter().map(|&e| g2.to_infix(e)).collect();
    assert_eq!(t1, t2);
    let p1 = cse(&g1, &r1);
    let p2 = cse(&g2, &r2);
    assert_eq!(p1, p2);
    assert_eq!(p1.to_infix_lines(&g1), p2.to_infix_lines(&g2));
}
