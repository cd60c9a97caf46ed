//! Human-readable reports of a spec: the Jacobians block by block (`estc jacobian`) and the
//! op table of the generated functions against the dense formulation (`estc ops`).

use std::collections::BTreeMap;
use std::fmt::Write as _;

use estimator_spec::model::Estimator;

use crate::elaborate::{SparseRow, SymbolicModel};
use crate::ir::ops::FunctionOps;
use crate::ir::{FilterIr, FunctionKind};
use crate::lower::LoweredFilter;
use crate::sym::{ExprId, Graph, Node, OpCount};

/// Structural zeros print as this.
const ZERO: &str = "·";

/// `estc jacobian`: F and every measurement's H, block by block, after CSE.
pub fn jacobian_text(spec: &Estimator) -> String {
    let mut model = SymbolicModel::new(spec);
    let mut out = String::new();
    let layout: Vec<String> = spec
        .states
        .iter()
        .map(|s| format!("{} {}..{}", s.name, s.offset, s.offset + s.len() - 1))
        .collect();
    let _ = writeln!(
        out,
        "{}: {} states ({})",
        spec.name,
        spec.state_len(),
        layout.join(", ")
    );
    let f = model.process_jacobian();
    let row_blocks: Vec<(String, usize, usize)> = spec
        .states
        .iter()
        .map(|s| (s.name.clone(), s.offset, s.len()))
        .collect();
    let nnz: usize = f.iter().map(Vec::len).sum();
    let _ = writeln!(
        out,
        "\nF = ∂f/∂x ({n}×{n}, {nnz} structural non-zeros)",
        n = spec.state_len()
    );
    out.push_str(&matrix_text(&mut model.graph, &f, &row_blocks, &row_blocks));
    for (m, meas) in spec.measurements.iter().enumerate() {
        let h = model.measurement_jacobian(m);
        let nnz: usize = h.iter().map(Vec::len).sum();
        let _ = writeln!(
            out,
            "\nH of {} ({}×{}, {} structural non-zeros)",
            meas.name,
            h.len(),
            spec.state_len(),
            nnz
        );
        let rows = vec![(meas.name.clone(), 0, h.len())];
        out.push_str(&matrix_text(&mut model.graph, &h, &rows, &row_blocks));
    }
    out
}

/// Prints the non-zero blocks of a sparse matrix, with shared subexpressions named.
fn matrix_text(
    graph: &mut Graph,
    rows: &[SparseRow],
    row_blocks: &[(String, usize, usize)],
    col_blocks: &[(String, usize, usize)],
) -> String {
    let entries: Vec<ExprId> = rows.iter().flatten().map(|&(_, e)| e).collect();
    let (defs, display) = name_shared(graph, &entries);
    let mut text_of: BTreeMap<(usize, usize), String> = BTreeMap::new();
    let mut k = 0;
    for (i, row) in rows.iter().enumerate() {
        for &(j, _) in row {
            text_of.insert((i, j), graph.to_infix(display[k]));
            k += 1;
        }
    }
    let mut out = String::new();
    if !defs.is_empty() {
        out.push_str("  where\n");
        for (name, e) in &defs {
            let _ = writeln!(out, "    {name} = {}", graph.to_infix(*e));
        }
    }
    let mut zero_blocks = 0;
    for (rname, r0, rn) in row_blocks {
        for (cname, c0, cn) in col_blocks {
            let any = (*r0..r0 + rn).any(|i| (*c0..c0 + cn).any(|j| text_of.contains_key(&(i, j))));
            if !any {
                zero_blocks += 1;
                continue;
            }
            let identity = rn == cn
                && (0..*rn).all(|a| {
                    (0..*cn).all(|b| {
                        let t = text_of.get(&(r0 + a, c0 + b));
                        if a == b {
                            t.is_some_and(|t| t == "1")
                        } else {
                            t.is_none()
                        }
                    })
                });
            if identity {
                let _ = writeln!(out, "  {rname} ← {cname}: I");
                continue;
            }
            let _ = writeln!(out, "  {rname} ← {cname}:");
            let cells: Vec<Vec<String>> = (0..*rn)
                .map(|a| {
                    (0..*cn)
                        .map(|b| {
                            text_of
                                .get(&(r0 + a, c0 + b))
                                .cloned()
                                .unwrap_or_else(|| ZERO.to_owned())
                        })
                        .collect()
                })
                .collect();
            let widths: Vec<usize> = (0..*cn)
                .map(|b| {
                    cells
                        .iter()
                        .map(|r| r[b].chars().count())
                        .max()
                        .unwrap_or(1)
                })
                .collect();
            for r in &cells {
                let padded: Vec<String> = r
                    .iter()
                    .zip(&widths)
                    .map(|(c, &w)| format!("{c}{}", " ".repeat(w - c.chars().count())))
                    .collect();
                let _ = writeln!(out, "    [ {} ]", padded.join("  "));
            }
        }
    }
    if zero_blocks > 0 {
        let _ = writeln!(out, "  ({zero_blocks} other blocks are structurally zero)");
    }
    out
}

/// Names the compound nodes used more than once among `roots` (`c1`, `c2`, …) and
/// rebuilds every root over those names. Returns the definitions (in dependency order) and
/// the rebuilt roots.
fn name_shared(graph: &mut Graph, roots: &[ExprId]) -> (Vec<(String, ExprId)>, Vec<ExprId>) {
    // Parent counts over the union DAG, each node's children visited once.
    let mut uses: BTreeMap<ExprId, usize> = BTreeMap::new();
    let mut order = Vec::new();
    let mut stack: Vec<(ExprId, bool)> = roots.iter().rev().map(|&r| (r, false)).collect();
    let mut seen = std::collections::BTreeSet::new();
    for &r in roots {
        *uses.entry(r).or_default() += 1;
    }
    while let Some((e, done)) = stack.pop() {
        if done {
            order.push(e);
            continue;
        }
        if !seen.insert(e) {
            continue;
        }
        stack.push((e, true));
        for c in graph.node(e).children() {
            *uses.entry(c).or_default() += 1;
            stack.push((c, false));
        }
    }
    let compound = |g: &Graph, e: ExprId| match g.node(e) {
        Node::Const(_) | Node::Symbol(_) => false,
        Node::Mul { factors, .. } => factors.len() > 1 || factors.iter().any(|&(_, p)| p != 1),
        _ => true,
    };
    let mut rebuilt: BTreeMap<ExprId, ExprId> = BTreeMap::new();
    let mut defs = Vec::new();
    for e in order {
        let node = graph.node(e).clone();
        let new = match node {
            Node::Const(_) | Node::Symbol(_) => e,
            Node::Add { constant, terms } => {
                let terms: Vec<(ExprId, f64)> =
                    terms.iter().map(|&(b, k)| (rebuilt[&b], k.get())).collect();
                graph.linear(constant.get(), &terms)
            }
            Node::Mul { coef, factors } => {
                let factors: Vec<(ExprId, i32)> =
                    factors.iter().map(|&(b, p)| (rebuilt[&b], p)).collect();
                graph.monomial(coef.get(), factors)
            }
            Node::Func(f, a) => {
                let a = rebuilt[&a];
                graph.func(f, a)
            }
        };
        let shared = uses.get(&e).copied().unwrap_or(0) > 1 && compound(graph, e);
        if shared {
            let name = format!("c{}", defs.len() + 1);
            let sym = graph.symbol(&name);
            defs.push((name, new));
            rebuilt.insert(e, sym);
        } else {
            rebuilt.insert(e, new);
        }
    }
    let display = roots.iter().map(|r| rebuilt[r]).collect();
    (defs, display)
}

/// Dense textbook counts for the same work, to compare against.
pub mod dense {
    use crate::sym::OpCount;

    /// `P ← F P Fᵀ + Q` with dense n×n matrices (two full products, Q added on the diagonal).
    pub fn predict(n: usize) -> OpCount {
        OpCount {
            mul: 2 * n * n * n,
            add: 2 * n * n * (n - 1) + n,
            ..OpCount::default()
        }
    }

    /// One scalar row, textbook: u = P Hᵀ, s = H u + r, K = u/s, x += K ν, P −= K uᵀ.
    pub fn row(n: usize) -> OpCount {
        OpCount {
            mul: n * n + n + n + n * n,
            add: n * (n - 1) + n + 1 + n + n * n,
            div: 1,
            ..OpCount::default()
        }
    }
}

/// `estc ops`: per generated function its ops by category, the dense count and the ratio.
pub fn ops_text(lf: &LoweredFilter, ir: &FilterIr) -> String {
    let n = lf.spec.state_len();
    let mut out = String::new();
    let blocks: Vec<String> = lf
        .covariance
        .blocks
        .iter()
        .map(|b| lf.block_label(b))
        .collect();
    let _ = writeln!(
        out,
        "{}: {} states, {} of {} covariance entries stored, {} independent block(s): {}",
        lf.spec.name,
        n,
        lf.covariance.stored(),
        n * (n + 1) / 2,
        lf.covariance.blocks.len(),
        blocks.join(" ")
    );
    let _ = writeln!(
        out,
        "{:<22} {:>6} {:>6} {:>6} {:>4} {:>5} {:>5} {:>6} {:>8} {:>7} {:>7} {:>7} {:>16}",
        "function",
        "add",
        "mul",
        "div",
        "neg",
        "sqrt",
        "trig",
        "total",
        "dense",
        "ratio",
        "renorm",
        "checks",
        "gain mul/add/div"
    );
    let mut line = |name: &str, ops: &FunctionOps, dense: &OpCount, gain: Option<OpCount>| {
        let c = &ops.core;
        let total = c.total();
        let ratio = dense.total() as f64 / total.max(1) as f64;
        let _ = writeln!(
            out,
            "{:<22} {:>6} {:>6} {:>6} {:>4} {:>5} {:>5} {:>6} {:>8} {:>6.1}x {:>7} {:>7} {:>16}",
            name,
            c.add,
            c.mul,
            c.div,
            c.neg,
            c.sqrt,
            c.trig + c.explog,
            total,
            dense.total(),
            ratio,
            ops.renormalize.total(),
            ops.checks.total(),
            gain.map_or_else(String::new, |g| format!("{}/{}/{}", g.mul, g.add, g.div))
        );
    };
    let p = ir.ops(&ir.predict);
    // The dense formulation evaluates f(x) too: charge it the same f-evaluation cost.
    line("predict", &p, &dense::predict(n), None);
    for (row, f) in lf.rows.iter().zip(&ir.rows) {
        let ops = ir.ops(f);
        let mut d = dense::row(n);
        d += lf.row_h_ops(row);
        line(
            &format!("update_{}", row.name),
            &ops,
            &d,
            Some(lf.row_gain_ops(row)),
        );
    }
    // Fused vector updates, against their rows fused one by one (`dense`: the rows' dense sum).
    for (v, f) in lf.vectors.iter().zip(&ir.vectors) {
        if !matches!(f.kind, FunctionKind::Vector { fused: true, .. }) {
            continue;
        }
        let ops = ir.ops(f);
        let mut d = OpCount::default();
        for &k in &v.rows {
            d += dense::row(n);
            d += lf.row_h_ops(&lf.rows[k]);
        }
        line(
            &format!(
                "update_{} (fused)",
                lf.spec.measurements[v.measurement].name
            ),
            &ops,
            &d,
            None,
        );
    }
    let _ = writeln!(
        out,
        "(ops: add counts add and sub; an FMA would count as two; `dense` is the textbook \
         n×n formulation of the same step; renormalisation and rejection checks are not in `total`; \
         `gain` is K = P Hᵀ/s alone, given H; `(fused)`: a measurement's rows in one vector \
         update, P corrected once)"
    );
    out
}

/// Per-step op counts of `predict` and of each row (`estc ops --steps`).
pub fn steps_text(lf: &LoweredFilter, ir: &FilterIr) -> String {
    let mut out = String::new();
    let step_line = |out: &mut String, label: &str, ops: OpCount| {
        let _ = writeln!(out, "  {label:<50} {:>5}  ({ops})", ops.total());
    };
    let _ = writeln!(out, "predict:");
    for s in &lf.predict.steps {
        step_line(&mut out, s.label, s.program.op_count());
    }
    for (r, f) in lf.rows.iter().zip(&ir.rows) {
        let _ = writeln!(out, "update_{}:", r.name);
        let mut programs = OpCount::default();
        for s in &r.steps {
            step_line(&mut out, s.label, s.program.op_count());
            programs += s.program.op_count();
        }
        let core = ir.ops(f).core;
        let rest = OpCount {
            add: core.add - programs.add,
            mul: core.mul - programs.mul,
            div: core.div - programs.div,
            ..OpCount::default()
        };
        step_line(&mut out, "gain, x and rank-one P correction", rest);
    }
    out
}
