//! Unit tests of the evaluator on hand-built models; expected values are written from
//! the formulas (MODEL.md, textbook identities), not copied from output.

use super::interp::Context;
use super::*;
use crate::model::*;

fn ex(kind: ExprKind, shape: Shape) -> Expr {
    Expr {
        kind,
        shape,
        span: Span::default(),
    }
}
fn num(v: f64) -> Expr {
    ex(ExprKind::Num(v), Shape::Scalar)
}
fn lit(vals: &[f64]) -> Expr {
    ex(
        ExprKind::Literal(vals.iter().map(|&v| num(v)).collect()),
        Shape::Vector(vals.len()),
    )
}
fn mat(rows: &[&[f64]]) -> Expr {
    let c = rows[0].len();
    ex(
        ExprKind::Literal(rows.iter().map(|r| lit(r)).collect()),
        Shape::Matrix(rows.len(), c),
    )
}
fn call(f: Builtin, args: Vec<Expr>, shape: Shape) -> Expr {
    ex(ExprKind::Call(f, args), shape)
}
fn bin(op: BinOp, a: Expr, b: Expr, shape: Shape) -> Expr {
    ex(ExprKind::Binary(op, Box::new(a), Box::new(b)), shape)
}
fn block(name: &str, ty: Type, offset: usize) -> StateBlock {
    StateBlock {
        name: name.into(),
        doc: String::new(),
        ty,
        offset,
        init: vec![0.0; ty.len()],
        init_var: vec![1.0; ty.len()],
        noise: None,
        renormalize: ty == Type::Quat,
        error_state: false,
        floor: None,
        ceiling: None,
        span: Span::default(),
    }
}

/// States p: vec3 (0..3), q: quat (3..7), s: scalar (7); params k: scalar, m: mat2x3;
/// input u: vec2. No process, no measurements (tests add them).
fn model() -> Estimator {
    Estimator {
        name: "t".into(),
        doc: String::new(),
        source_hash: Default::default(),
        precision: Precision::F64,
        period: Period {
            name: "dt".into(),
            default: 0.1,
        },
        states: vec![
            block("p", Type::Vector(3), 0),
            block("q", Type::Quat, 3),
            block("s", Type::Scalar, 7),
        ],
        params: vec![
            Param {
                name: "k".into(),
                doc: String::new(),
                ty: Type::Scalar,
                default: vec![2.0],
                span: Span::default(),
            },
            Param {
                name: "m".into(),
                doc: String::new(),
                ty: Type::Matrix(2, 3),
                default: vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
                span: Span::default(),
            },
        ],
        inputs: vec![Input {
            name: "u".into(),
            doc: String::new(),
            ty: Type::Vector(2),
            span: Span::default(),
        }],
        process: Process::default(),
        measurements: vec![],
    }
}

const X: [f64; 8] = [1.0, -2.0, 0.5, 0.5, 0.5, -0.5, 0.5, 3.0];
const PARAMS: [f64; 7] = [2.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
const INPUTS: [f64; 2] = [0.25, -4.0];

fn eval_in(m: &Estimator, e: &Expr) -> Result<Tensor<f64>, EvalError> {
    Context::new(m, &X, &PARAMS, &INPUTS, 0.1)?.eval(e)
}
fn eval(e: &Expr) -> Vec<f64> {
    match eval_in(&model(), e) {
        Ok(t) => t.into_data(),
        Err(err) => panic!("evaluation failed: {err}"),
    }
}
fn close(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() <= 1e-12 * (1.0 + y.abs()))
}

#[test]
fn leaves_and_operators() {
    use Shape::*;
    let s = |i| ex(ExprKind::State(i), [Vector(3), Vector(4), Scalar][i]);
    let k = ex(ExprKind::Param(0), Scalar);
    let m = ex(ExprKind::Param(1), Matrix(2, 3));
    let u = ex(ExprKind::Input(0), Vector(2));
    let cases: Vec<(&str, Expr, Vec<f64>)> = vec![
        ("state p", s(0), vec![1.0, -2.0, 0.5]),
        ("state q", s(1), vec![0.5, 0.5, -0.5, 0.5]),
        ("state s", s(2), vec![3.0]),
        ("param m", m.clone(), vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]),
        ("input u", u.clone(), vec![0.25, -4.0]),
        ("period", ex(ExprKind::Period, Scalar), vec![0.1]),
        (
            "neg",
            ex(ExprKind::Neg(Box::new(u.clone())), Vector(2)),
            vec![-0.25, 4.0],
        ),
        (
            "add",
            bin(BinOp::Add, s(0), lit(&[1.0, 1.0, 1.0]), Vector(3)),
            vec![2.0, -1.0, 1.5],
        ),
        (
            "sub",
            bin(BinOp::Sub, u.clone(), u.clone(), Vector(2)),
            vec![0.0, 0.0],
        ),
        (
            "scalar*vec",
            bin(BinOp::Mul, k.clone(), u.clone(), Vector(2)),
            vec![0.5, -8.0],
        ),
        (
            "vec*scalar",
            bin(BinOp::Mul, u.clone(), k.clone(), Vector(2)),
            vec![0.5, -8.0],
        ),
        // [1 2 3; 4 5 6] * [1 -2 0.5] = [1-4+1.5, 4-10+3]
        (
            "mat*vec",
            bin(BinOp::Mul, m.clone(), s(0), Vector(2)),
            vec![-1.5, -3.0],
        ),
        // [1 2 3; 4 5 6] * [[1,0],[0,1],[1,1]] = [[4,5],[10,11]]
        (
            "mat*mat",
            bin(
                BinOp::Mul,
                m.clone(),
                mat(&[&[1.0, 0.0], &[0.0, 1.0], &[1.0, 1.0]]),
                Matrix(2, 2),
            ),
            vec![4.0, 5.0, 10.0, 11.0],
        ),
        (
            "div",
            bin(BinOp::Div, u.clone(), k.clone(), Vector(2)),
            vec![0.125, -2.0],
        ),
        (
            "pow",
            ex(ExprKind::Pow(Box::new(k.clone()), 3), Scalar),
            vec![8.0],
        ),
        (
            "pow neg",
            ex(ExprKind::Pow(Box::new(k.clone()), -2), Scalar),
            vec![0.25],
        ),
        (
            "index vec",
            ex(ExprKind::Index(Box::new(s(0)), 1), Scalar),
            vec![-2.0],
        ),
        (
            "index row",
            ex(ExprKind::Index(Box::new(m.clone()), 1), Vector(3)),
            vec![4.0, 5.0, 6.0],
        ),
        (
            "index2",
            ex(ExprKind::Index2(Box::new(m.clone()), 0, 2), Scalar),
            vec![3.0],
        ),
        (
            "transpose",
            call(Builtin::Transpose, vec![m.clone()], Matrix(3, 2)),
            vec![1.0, 4.0, 2.0, 5.0, 3.0, 6.0],
        ),
        (
            "dot",
            call(Builtin::Dot, vec![s(0), s(0)], Scalar),
            vec![5.25],
        ),
        (
            "norm",
            call(Builtin::Norm, vec![lit(&[3.0, 4.0])], Scalar),
            vec![5.0],
        ),
        // (1,-2,0.5) x (0,1,2) = (-4-0.5, 0-2, 1-0)
        (
            "cross",
            call(Builtin::Cross, vec![s(0), lit(&[0.0, 1.0, 2.0])], Vector(3)),
            vec![-4.5, -2.0, 1.0],
        ),
        (
            "sqrt",
            call(Builtin::Sqrt, vec![num(2.25)], Scalar),
            vec![1.5],
        ),
        (
            "sin",
            call(Builtin::Sin, vec![num(0.3)], Scalar),
            vec![0.3f64.sin()],
        ),
        (
            "cos",
            call(Builtin::Cos, vec![num(0.3)], Scalar),
            vec![0.3f64.cos()],
        ),
        (
            "tan",
            call(Builtin::Tan, vec![num(0.3)], Scalar),
            vec![0.3f64.tan()],
        ),
        (
            "exp",
            call(Builtin::Exp, vec![num(0.3)], Scalar),
            vec![0.3f64.exp()],
        ),
        (
            "ln",
            call(Builtin::Ln, vec![num(0.3)], Scalar),
            vec![0.3f64.ln()],
        ),
    ];
    for (name, e, want) in cases {
        let got = eval(&e);
        assert!(close(&got, &want), "{name}: got {got:?}, want {want:?}");
    }
}

#[test]
fn dcm_of_a_pure_yaw_is_the_heading_rotation() {
    // q = [cos(psi/2), 0, 0, sin(psi/2)]: heading psi; NED -> body is a rotation by -psi about z.
    for psi in [0.0, 0.3, -1.2, 2.5] {
        let (h0, h3) = ((psi / 2.0f64).cos(), (psi / 2.0f64).sin());
        let got = eval(&call(
            Builtin::Dcm,
            vec![lit(&[h0, 0.0, 0.0, h3])],
            Shape::Matrix(3, 3),
        ));
        let (c, s) = (psi.cos(), psi.sin());
        let want = [c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0];
        assert!(close(&got, &want), "psi {psi}: {got:?}");
    }
}

#[test]
fn dcm_matches_model_md_element_by_element() {
    let [q0, q1, q2, q3] = [0.5, 0.5, -0.5, 0.5];
    let want = [
        q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3,
        2.0 * (q1 * q2 + q0 * q3),
        2.0 * (q1 * q3 - q0 * q2),
        2.0 * (q1 * q2 - q0 * q3),
        q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3,
        2.0 * (q2 * q3 + q0 * q1),
        2.0 * (q1 * q3 + q0 * q2),
        2.0 * (q2 * q3 - q0 * q1),
        q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3,
    ];
    let q = ex(ExprKind::State(1), Shape::Vector(4));
    assert!(close(
        &eval(&call(Builtin::Dcm, vec![q], Shape::Matrix(3, 3))),
        &want
    ));
}

#[test]
fn omega_times_q_is_the_hamilton_product_with_the_rate() {
    // Omega(w) q = q ⊗ (0, w) for a scalar-first Hamilton quaternion and body rates.
    let [q0, q1, q2, q3] = [0.5, 0.5, -0.5, 0.5];
    let [p, q, r] = [0.3, -0.7, 1.1];
    let want = [
        -q1 * p - q2 * q - q3 * r,
        q0 * p + q2 * r - q3 * q,
        q0 * q - q1 * r + q3 * p,
        q0 * r + q1 * q - q2 * p,
    ];
    let om = call(Builtin::Omega, vec![lit(&[p, q, r])], Shape::Matrix(4, 4));
    let e = bin(
        BinOp::Mul,
        om,
        ex(ExprKind::State(1), Shape::Vector(4)),
        Shape::Vector(4),
    );
    assert!(close(&eval(&e), &want));
}

#[test]
fn skew_times_b_is_the_cross_product() {
    let (a, b) = ([0.3, -1.0, 2.0], [1.5, 0.25, -0.5]);
    let sk = call(Builtin::Skew, vec![lit(&a)], Shape::Matrix(3, 3));
    let lhs = eval(&bin(BinOp::Mul, sk, lit(&b), Shape::Vector(3)));
    let rhs = eval(&call(
        Builtin::Cross,
        vec![lit(&a), lit(&b)],
        Shape::Vector(3),
    ));
    assert!(close(&lhs, &rhs));
    let want = [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ];
    assert!(close(&rhs, &want));
}

#[test]
fn process_applies_transitions_with_lets_in_order() {
    let mut m = model();
    // let a = dt * k; let b = a * u[0]; s = s + b; p = p * a. q has no transition.
    let local = |i| ex(ExprKind::Local(i), Shape::Scalar);
    m.process.lets = vec![
        Let {
            name: "a".into(),
            value: bin(
                BinOp::Mul,
                ex(ExprKind::Period, Shape::Scalar),
                ex(ExprKind::Param(0), Shape::Scalar),
                Shape::Scalar,
            ),
        },
        Let {
            name: "b".into(),
            value: bin(
                BinOp::Mul,
                local(0),
                ex(
                    ExprKind::Index(Box::new(ex(ExprKind::Input(0), Shape::Vector(2))), 0),
                    Shape::Scalar,
                ),
                Shape::Scalar,
            ),
        },
    ];
    m.process.transitions = vec![
        Transition {
            state: 2,
            value: bin(
                BinOp::Add,
                ex(ExprKind::State(2), Shape::Scalar),
                local(1),
                Shape::Scalar,
            ),
        },
        Transition {
            state: 0,
            value: bin(
                BinOp::Mul,
                ex(ExprKind::State(0), Shape::Vector(3)),
                local(0),
                Shape::Vector(3),
            ),
        },
    ];
    let dt = 0.5;
    let got = m.eval_process(&X, &PARAMS, &INPUTS, dt);
    let a = dt * 2.0;
    let b = a * 0.25;
    let want = [
        X[0] * a,
        X[1] * a,
        X[2] * a,
        X[3],
        X[4],
        X[5],
        X[6],
        X[7] + b,
    ];
    assert_eq!(got.as_deref().map(|v| close(v, &want)), Ok(true), "{got:?}");
}

#[test]
fn measurement_value_and_errors() {
    let mut m = model();
    let meas = |model: Expr, ty: Type| Measurement {
        name: "z".into(),
        doc: String::new(),
        ty,
        rows: vec![],
        lets: vec![],
        model,
        variance: vec![1.0; ty.len()],
        gate: None,
        bound: None,
        delay: 0.0,
        compass: None,
        health: false,
        span: Span::default(),
    };
    m.measurements = vec![
        meas(
            bin(
                BinOp::Mul,
                ex(ExprKind::Param(1), Shape::Matrix(2, 3)),
                ex(ExprKind::State(0), Shape::Vector(3)),
                Shape::Vector(2),
            ),
            Type::Vector(2),
        ),
        meas(ex(ExprKind::Period, Shape::Scalar), Type::Scalar),
        meas(ex(ExprKind::State(9), Shape::Scalar), Type::Scalar),
        meas(ex(ExprKind::State(0), Shape::Vector(3)), Type::Scalar),
        meas(
            bin(
                BinOp::Mul,
                lit(&[1.0, 2.0]),
                lit(&[1.0, 2.0]),
                Shape::Scalar,
            ),
            Type::Scalar,
        ),
        meas(
            ex(
                ExprKind::Index(Box::new(lit(&[1.0, 2.0])), 2),
                Shape::Scalar,
            ),
            Type::Scalar,
        ),
        meas(ex(ExprKind::Local(0), Shape::Scalar), Type::Scalar),
    ];
    assert_eq!(
        m.eval_measurement(0, &X, &PARAMS, &INPUTS),
        Ok(vec![-1.5, -3.0])
    );
    // The period in a measurement model has its nominal value.
    m.period.default = 0.25;
    assert_eq!(m.eval_measurement(1, &X, &PARAMS, &INPUTS), Ok(vec![0.25]));
    assert_eq!(
        m.eval_measurement(2, &X, &PARAMS, &INPUTS),
        Err(EvalError::UnknownIndex {
            what: "state",
            index: 9
        })
    );
    assert!(matches!(
        m.eval_measurement(3, &X, &PARAMS, &INPUTS),
        Err(EvalError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        m.eval_measurement(4, &X, &PARAMS, &INPUTS),
        Err(EvalError::Operand { op: "*", .. })
    ));
    assert!(matches!(
        m.eval_measurement(5, &X, &PARAMS, &INPUTS),
        Err(EvalError::OutOfRange { index: 2, .. })
    ));
    assert_eq!(
        m.eval_measurement(6, &X, &PARAMS, &INPUTS),
        Err(EvalError::UnknownIndex {
            what: "local",
            index: 0
        })
    );
    assert_eq!(
        m.eval_measurement(7, &X, &PARAMS, &INPUTS),
        Err(EvalError::UnknownIndex {
            what: "measurement",
            index: 7
        })
    );
    assert_eq!(
        m.eval_measurement(0, &X[..7], &PARAMS, &INPUTS),
        Err(EvalError::Length {
            what: "state",
            expected: 8,
            found: 7
        })
    );
    assert_eq!(
        m.eval_process(&X, &PARAMS, &INPUTS[..1], 0.1),
        Err(EvalError::Length {
            what: "input",
            expected: 2,
            found: 1
        })
    );
}
