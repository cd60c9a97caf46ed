//! Scale tests: the tracking filter's symbolic predict (19 states, `P` as 190 symbols,
//! `F·P·Fᵀ + Q`) and one magnetometer update row, and a 40-state variant, built,
//! differentiated and CSE'd, with the result checked numerically against a dense
//! evaluation of the same formulas. Graph sizes and op counts are printed; speed is the
//! benchmarks' business, not a unit test's.

// Matrix formulas read best with explicit (i, j) indices.
#![allow(clippy::needless_range_loop)]

use codegen::sym::{cse, ExprId, Graph, SymbolId};

struct Model {
    g: Graph,
    x: Vec<ExprId>,
    /// `P[i][j]` for `i <= j`, symmetric view.
    p: Vec<Vec<ExprId>>,
    q: Vec<ExprId>,
}

/// States: r 0-2, v 3-5, a 6-8, q 9-12, w 13-15, b_g 16-18, then `extra` random-walk
/// parameters (gyro scale factors and more) up to `n` states.
fn model(n: usize) -> Model {
    let mut g = Graph::new();
    let x: Vec<ExprId> = (0..n).map(|i| g.symbol(&format!("x{i}"))).collect();
    let mut p = vec![vec![x[0]; n]; n];
    for i in 0..n {
        for j in i..n {
            let s = g.symbol(&format!("P{i}_{j}"));
            p[i][j] = s;
            p[j][i] = s;
        }
    }
    let q = (0..n).map(|i| g.symbol(&format!("Q{i}"))).collect();
    Model { g, x, p, q }
}

fn process(m: &mut Model, te: f64) -> Vec<ExprId> {
    let g = &mut m.g;
    let x = m.x.clone();
    let mut f = x.clone();
    for i in 0..3 {
        f[i] = {
            let s = g.scale(x[3 + i], te);
            g.add(x[i], s)
        };
        f[3 + i] = {
            let s = g.scale(x[6 + i], te);
            g.add(x[3 + i], s)
        };
    }
    let (p, qq, r) = (x[13], x[14], x[15]);
    let q = [x[9], x[10], x[11], x[12]];
    // dq = 1/2 Omega(w) q with Omega rows [0 -p -q -r; p 0 r -q; q -r 0 p; r q -p 0].
    let omega = [
        [(p, -1.0, 1), (qq, -1.0, 2), (r, -1.0, 3)],
        [(p, 1.0, 0), (r, 1.0, 2), (qq, -1.0, 3)],
        [(qq, 1.0, 0), (r, -1.0, 1), (p, 1.0, 3)],
        [(r, 1.0, 0), (qq, 1.0, 1), (p, -1.0, 2)],
    ];
    for (i, row) in omega.iter().enumerate() {
        let mut terms = Vec::new();
        for &(w, s, k) in row {
            let t = g.mul(w, q[k]);
            terms.push((t, s * te / 2.0));
        }
        let d = g.linear(0.0, &terms);
        f[9 + i] = g.add(q[i], d);
    }
    f
}

/// The non-zero entries of the gradient of `e`, as `(state index, derivative)`.
fn nonzero_diffs(g: &mut Graph, e: ExprId, ids: &[SymbolId]) -> Vec<(usize, ExprId)> {
    let mut out = Vec::new();
    for (l, &s) in ids.iter().enumerate() {
        let d = g.diff(e, s);
        if !g.is_zero(d) {
            out.push((l, d));
        }
    }
    out
}

/// `F·P·Fᵀ + Q` (upper triangle, row-major) with `F = ∂f/∂x`, zero entries of `F` dropped.
fn covariance_predict(m: &mut Model, f: &[ExprId]) -> Vec<ExprId> {
    let n = m.x.len();
    let ids: Vec<SymbolId> = m.x.iter().map(|&e| m.g.symbol_id(e).unwrap()).collect();
    let g = &mut m.g;
    let jac: Vec<Vec<(usize, ExprId)>> = f.iter().map(|&fi| nonzero_diffs(g, fi, &ids)).collect();
    // Structural non-zeros of F, counted by hand from the model: r and v rows 2 each,
    // a rows 1, each q row 4 (q) + 3 (w), w and b_g rows 1, extra parameters 1.
    let nonzeros: usize = jac.iter().map(Vec::len).sum();
    assert_eq!(nonzeros, 6 + 6 + 3 + 28 + 3 + 3 + (n - 19));
    let fp: Vec<Vec<ExprId>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|k| {
                    let terms: Vec<ExprId> =
                        jac[i].iter().map(|&(l, fl)| g.mul(fl, m.p[l][k])).collect();
                    g.sum(&terms)
                })
                .collect()
        })
        .collect();
    let mut out = Vec::new();
    for i in 0..n {
        for j in i..n {
            let mut terms: Vec<ExprId> =
                jac[j].iter().map(|&(l, fl)| g.mul(fp[i][l], fl)).collect();
            if i == j {
                terms.push(m.q[i]);
            }
            out.push(g.sum(&terms));
        }
    }
    out
}

/// One scalar update row of the magnetometer `h = C(q) m` (row 0), Joseph-free form:
/// `PHᵀ`, `s = H P Hᵀ + R`, `K = PHᵀ / s`, `P − K (PHᵀ)ᵀ` (upper triangle).
fn mag_update_row(m: &mut Model) -> Vec<ExprId> {
    let n = m.x.len();
    let ids: Vec<SymbolId> = m.x.iter().map(|&e| m.g.symbol_id(e).unwrap()).collect();
    let g = &mut m.g;
    let (q0, q1, q2, q3) = (m.x[9], m.x[10], m.x[11], m.x[12]);
    let (mn, md) = (0.454, 0.891);
    // C row 0: [q0²+q1²-q2²-q3², 2(q1q2+q0q3), 2(q1q3-q0q2)] · [mn, 0, md]
    let sq = |g: &mut Graph, a| g.powi(a, 2);
    let (a0, a1, a2, a3) = (sq(g, q0), sq(g, q1), sq(g, q2), sq(g, q3));
    let c00 = g.linear(0.0, &[(a0, 1.0), (a1, 1.0), (a2, -1.0), (a3, -1.0)]);
    let t1 = g.mul(q1, q3);
    let t2 = g.mul(q0, q2);
    let c02 = g.linear(0.0, &[(t1, 2.0), (t2, -2.0)]);
    let h = g.linear(0.0, &[(c00, mn), (c02, md)]);
    let hrow = nonzero_diffs(g, h, &ids);
    let pht: Vec<ExprId> = (0..n)
        .map(|i| {
            let t: Vec<ExprId> = hrow.iter().map(|&(l, hl)| g.mul(m.p[i][l], hl)).collect();
            g.sum(&t)
        })
        .collect();
    let rr = g.symbol("R");
    let mut st: Vec<ExprId> = hrow.iter().map(|&(l, hl)| g.mul(hl, pht[l])).collect();
    st.push(rr);
    let s = g.sum(&st);
    let inv = g.powi(s, -1);
    let mut out = Vec::new();
    for i in 0..n {
        for j in i..n {
            let k = g.mul(pht[i], inv);
            let kp = g.mul(k, pht[j]);
            out.push(g.sub(m.p[i][j], kp));
        }
    }
    out
}

/// Dense numeric reference of `F·P·Fᵀ + Q` using the symbolic `F` evaluated numerically,
/// against the program's output: checks the sums, not the derivative (tested elsewhere).
fn check_predict(m: &Model, f: &[ExprId], roots: &[ExprId], env: &[f64]) {
    let n = m.x.len();
    let ids: Vec<SymbolId> = m.x.iter().map(|&e| m.g.symbol_id(e).unwrap()).collect();
    // Finite-difference-free F: the process model is polynomial; use central differences
    // of the numeric f with a step small enough for the quadratic terms to be exact-ish.
    let fx = |env: &[f64]| m.g.eval_many(f, env);
    let mut jac = vec![vec![0.0; n]; n];
    for (l, s) in ids.iter().enumerate() {
        let h = 1e-6;
        let mut e1 = env.to_vec();
        let mut e2 = env.to_vec();
        e1[s.index()] += h;
        e2[s.index()] -= h;
        let (a, b) = (fx(&e1), fx(&e2));
        for i in 0..n {
            jac[i][l] = (a[i] - b[i]) / (2.0 * h);
        }
    }
    let pv = |i: usize, j: usize| m.g.eval(m.p[i][j], env);
    let program = cse(&m.g, roots);
    let got = program.eval(env);
    let mut idx = n; // roots = f then the covariance
    for i in 0..n {
        for j in i..n {
            let mut want = 0.0;
            for a in 0..n {
                for b in 0..n {
                    want += jac[i][a] * pv(a, b) * jac[j][b];
                }
            }
            if i == j {
                want += m.g.eval(m.q[i], env);
            }
            assert!(
                (got[idx] - want).abs() <= 1e-6 * (1.0 + want.abs()),
                "P'[{i}][{j}]: {} vs {want}",
                got[idx]
            );
            idx += 1;
        }
    }
}

fn env_for(g: &Graph) -> Vec<f64> {
    // Deterministic pseudo-random values in [-1, 1] (an LCG; no external RNG needed).
    let mut s: u64 = 0x2545_f491_4f6c_dd1d;
    (0..g.symbol_count())
        .map(|_| {
            s = s
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        })
        .collect()
}

fn run(n: usize) {
    let mut m = model(n);
    let f = process(&mut m, 0.04);
    let cov = covariance_predict(&mut m, &f);
    let mut roots = f.clone();
    roots.extend(&cov);
    let predict = cse(&m.g, &roots);
    let predict_nodes = m.g.len();
    let upd = mag_update_row(&mut m);
    let update = cse(&m.g, &upd);
    // Sizes, not times: timing belongs in benchmarks, not in unit tests.
    eprintln!(
        "{n} states: predict {predict_nodes} nodes, {}; +update row {}; graph {} nodes",
        predict.op_count(),
        update.op_count(),
        m.g.len()
    );
    let env = env_for(&m.g);
    check_predict(&m, &f, &roots, &env);
    let got = update.eval(&env);
    let want = m.g.eval_many(&upd, &env);
    for (a, b) in got.iter().zip(&want) {
        assert!(
            (a - b).abs() <= 1e-9 * (1.0 + b.abs()),
            "update: {a} vs {b}"
        );
    }
}

#[test]
fn tracking_filter_19_states() {
    run(19);
}

#[test]
fn forty_states() {
    run(40);
}
