//! Function bodies: IR statements printed as C99, one statement each, in IR order, the
//! same expressions as the Rust printer writes them (`codegen/src/emit/rust/body.rs`).
//!
//! Every `Let` is a `const` local of the scalar type. A local read once, by the next
//! statement of its list, is written into that statement, parenthesised by precedence
//! exactly as in Rust (`f->p[4] -= u1 * k3;`): C's `+ - * /` have Rust's precedence and
//! left associativity, and with `-ffp-contract=off` and `FLT_EVAL_METHOD == 0` each
//! operator rounds to the scalar type on its own, as in Rust. An [`Stmt::Exit`] returns a
//! reject code (writing the innovation through the out pointer when accepted) or, in a
//! vector update's row scope, sets the row's result and the scope's outputs and jumps to
//! the end of the scope.
//!
//! A fused vector update's row outputs (its gains `u` and `k`) are `volatile` arrays, one
//! per output group, and its single pass over P reads them tile by tile (the IR's order:
//! column tiles, rows within a tile): a tile's `k` gains into `const` locals at the tile's
//! start, each row's `u` gains at the row's start. Each value is read from memory once where
//! the code reads it, so gcc keeps a tile's gains in registers; as plain locals, all 114
//! gains of a 19-state update are live across the pass, and gcc spills them and reloads one
//! at every use. No arithmetic changes: the values are the ones stored.

use std::collections::{HashMap, HashSet};
use std::fmt::Write as _;

use super::names::CNames;
use super::Precision;
use crate::ir::{
    BinOp, Cond, Exit, FilterIr, Function, FunctionKind, Local, Operand, Place, Rhs, Stmt,
};
use crate::lower::LoweredFilter;
use crate::sym::Func;

/// Precedences of printed expressions: sums, products, atoms (names, calls, literals).
const SUM: u8 = 1;
const PRODUCT: u8 = 2;
const ATOM: u8 = 3;

fn precedence(op: BinOp) -> u8 {
    match op {
        BinOp::Add | BinOp::Sub => SUM,
        BinOp::Mul | BinOp::Div => PRODUCT,
    }
}

/// Where an [`Stmt::Exit`] goes.
#[derive(Clone)]
enum ExitTo {
    /// `return` from a row function.
    Return,
    /// The end of a vector update's row scope: result `slot`, these outputs, and the label
    /// after the scope.
    RowScope {
        slot: usize,
        outputs: Vec<Local>,
        label: String,
    },
}

/// Prints the statements of one function.
pub(super) struct BodyPrinter<'a> {
    lf: &'a LoweredFilter,
    ir: &'a FilterIr,
    names: &'a CNames,
    precision: Precision,
    f: &'a Function,
    locals: Vec<String>,
    /// Locals printed as an expression instead of a name (`y`, `y[1]`, `dt`, inlined
    /// operations), with the expression's precedence.
    inline: HashMap<Local, (String, u8)>,
    uses: Vec<usize>,
    /// Row outputs kept in a `volatile` array: (array, index).
    memory: HashMap<Local, (String, usize)>,
    /// Row outputs read into a `const` local of their own name in the current block.
    cached: HashSet<Local>,
    exit_to: Vec<ExitTo>,
    scopes: usize,
    out: String,
    depth: usize,
}

impl<'a> BodyPrinter<'a> {
    pub(super) fn new(
        lf: &'a LoweredFilter,
        ir: &'a FilterIr,
        names: &'a CNames,
        precision: Precision,
        f: &'a Function,
    ) -> Self {
        let mut p = BodyPrinter {
            lf,
            ir,
            names,
            precision,
            f,
            locals: names.locals(lf, f),
            inline: HashMap::new(),
            uses: vec![0; f.locals.len()],
            memory: HashMap::new(),
            cached: HashSet::new(),
            exit_to: vec![ExitTo::Return],
            scopes: 0,
            out: String::new(),
            depth: 1,
        };
        p.count_uses(&f.body);
        p
    }

    /// The function's statements, one per line, indented one level.
    pub(super) fn body(mut self) -> String {
        let f = self.f;
        if let FunctionKind::Vector { measurement, .. } = f.kind {
            let disabled = self.names.reject(crate::ir::Reject::Disabled);
            for k in 0..self.lf.measurement_rows(measurement) {
                self.line(&format!("result[{k}] = {disabled};"));
            }
        }
        self.list(&f.body, true);
        self.out
    }

    fn line(&mut self, text: &str) {
        for _ in 0..self.depth {
            self.out.push_str("    ");
        }
        self.out.push_str(text);
        self.out.push('\n');
    }

    /// `head {`, then the lines of `inner` one level deeper, then `close`.
    fn nest(&mut self, head: &str, close: &str, inner: impl FnOnce(&mut Self)) {
        self.line(&format!("{head}{{"));
        self.depth += 1;
        inner(self);
        self.depth -= 1;
        self.line(close);
    }

    fn count_uses(&mut self, list: &[Stmt]) {
        for stmt in list {
            for o in stmt.operands() {
                if let Operand::Local(l) = o {
                    self.uses[l.index()] += 1;
                }
            }
            for inner in stmt.nested() {
                self.count_uses(inner);
            }
        }
    }

    /// A statement list; `tail` when its last [`Stmt::Exit`] ends the enclosing function or
    /// row scope.
    fn list(&mut self, list: &[Stmt], tail: bool) {
        let mut k = 0;
        while k < list.len() {
            let run = self.rank_one_run(&list[k..]);
            if run > 0 {
                self.tiled_pass(&list[k..k + run]);
                k += run;
                continue;
            }
            let next = list.get(k + 1);
            self.stmt(&list[k], next, tail && k + 1 == list.len());
            k += 1;
        }
    }

    /// The two row outputs a rank-one term of the single pass multiplies (`u`, `k`), when
    /// `pair` is such a term and the update it is written into.
    fn rank_one_term(&self, pair: &[Stmt]) -> Option<(Local, Local)> {
        let [Stmt::Let { dst, rhs, .. }, Stmt::Update { place, value, .. }] = pair else {
            return None;
        };
        let Rhs::Binary(BinOp::Mul, Operand::Local(u), Operand::Local(k)) = rhs else {
            return None;
        };
        let stored = self.memory.contains_key(u) && self.memory.contains_key(k);
        let into = matches!(place, Place::Cov(_)) && *value == Operand::Local(*dst);
        (stored && into && self.uses[dst.index()] == 1).then_some((*u, *k))
    }

    /// The number of statements (term, update, term, update, …) of the single pass that
    /// start `list`: 0 unless at least two terms.
    fn rank_one_run(&self, list: &[Stmt]) -> usize {
        let pairs = list
            .chunks_exact(2)
            .take_while(|pair| self.rank_one_term(pair).is_some())
            .count();
        if pairs >= 2 {
            2 * pairs
        } else {
            0
        }
    }

    /// The single pass, `{ k gains; { u gains; updates } … }` per tile: rows are runs of
    /// terms whose `u` has one index; a tile ends where that index goes back.
    fn tiled_pass(&mut self, run: &[Stmt]) {
        let terms: Vec<(Local, Local)> = run
            .chunks_exact(2)
            .filter_map(|pair| self.rank_one_term(pair))
            .collect();
        // Tiles of rows, each row the range `start..end` of its term indices.
        let mut tiles: Vec<Vec<(usize, usize)>> = Vec::new();
        for (t, (u, _)) in terms.iter().enumerate() {
            let at = self.memory[u].1;
            let prev = t.checked_sub(1).map(|p| self.memory[&terms[p].0].1);
            match (prev, tiles.last_mut()) {
                (Some(prev), Some(tile)) if prev == at => {
                    if let Some(row) = tile.last_mut() {
                        row.1 = t + 1;
                    }
                }
                (Some(prev), Some(tile)) if prev < at => tile.push((t, t + 1)),
                _ => tiles.push(vec![(t, t + 1)]),
            }
        }
        for tile in tiles {
            self.nest("", "}", |p| {
                let ks: Vec<Local> = tile
                    .iter()
                    .flat_map(|&(start, end)| terms[start..end].iter().map(|&(_, k)| k))
                    .collect();
                p.read_outputs(&ks);
                for &(start, end) in &tile {
                    p.nest("", "}", |p| {
                        let us: Vec<Local> = terms[start..end].iter().map(|&(u, _)| u).collect();
                        p.read_outputs(&us);
                        p.list_plain(&run[2 * start..2 * end]);
                        p.forget(&us);
                    });
                }
                p.forget(&ks);
            });
        }
    }

    /// `list` one statement after the other (no pass detection).
    fn list_plain(&mut self, list: &[Stmt]) {
        for (k, stmt) in list.iter().enumerate() {
            self.stmt(stmt, list.get(k + 1), false);
        }
    }

    /// `const S name = array[index];` once for each of `outputs` (first use order).
    fn read_outputs(&mut self, outputs: &[Local]) {
        for l in outputs {
            if !self.cached.insert(*l) {
                continue;
            }
            let (array, index) = &self.memory[l];
            let text = format!(
                "const {} {} = {array}[{index}];",
                self.names.scalar(),
                self.locals[l.index()]
            );
            self.line(&text);
        }
    }

    fn forget(&mut self, outputs: &[Local]) {
        for l in outputs {
            self.cached.remove(l);
        }
    }

    /// A product or sum read once, by the next statement, is written into it.
    fn inlined_into_next(&self, dst: Local, rhs: &Rhs, next: Option<&Stmt>) -> bool {
        let read_next = next
            .is_some_and(|n| n.operands().contains(&Operand::Local(dst)) && n.nested().is_empty());
        matches!(rhs, Rhs::Binary(..)) && self.uses[dst.index()] == 1 && read_next
    }

    fn stmt(&mut self, stmt: &Stmt, next: Option<&Stmt>, tail: bool) {
        match stmt {
            Stmt::Let { dst, rhs, .. } => self.let_(*dst, rhs, next),
            Stmt::Store { place, value } => {
                let (place, value) = (self.place(place), self.operand(value));
                self.line(&format!("{place} = {value};"));
            }
            Stmt::Update { place, op, value } => {
                let (place, value) = (self.place(place), self.operand(value));
                let op = match op {
                    BinOp::Add => "+=",
                    BinOp::Sub => "-=",
                    BinOp::Mul => "*=",
                    BinOp::Div => "/=",
                };
                self.line(&format!("{place} {op} {value};"));
            }
            Stmt::Block(inner) => self.nest("", "}", |p| p.list(inner, false)),
            Stmt::If {
                cond,
                then,
                otherwise,
            } => {
                let cond = self.cond(cond);
                if otherwise.is_empty() {
                    self.nest(&format!("if ({cond}) "), "}", |p| p.list(then, false));
                } else {
                    self.nest(&format!("if ({cond}) "), "} else {", |p| {
                        p.list(then, false)
                    });
                    self.depth += 1;
                    self.list(otherwise, false);
                    self.depth -= 1;
                    self.line("}");
                }
            }
            Stmt::Exit { exit, values } => self.exit(exit, values, tail),
            Stmt::RowScope {
                slot,
                outputs,
                groups,
                body,
                ..
            } => self.row_scope(*slot, outputs, groups, body),
            Stmt::CallRow { slot, row } => self.call_row(*slot, *row),
            Stmt::MaskedCorrection {
                u,
                nu_over_s,
                inv_s,
            } => {
                let u: Vec<String> = u.iter().map(|o| self.operand(o)).collect();
                let (nu_over_s, inv_s) = (self.operand(nu_over_s), self.operand(inv_s));
                let scalar = self.names.scalar();
                let n = self.names.constant("n_states");
                self.line(&format!("{}(", self.names.item("correct_masked")));
                self.depth += 1;
                self.line("f,");
                self.line(&format!("(const {scalar}[{n}]){{{}}},", u.join(", ")));
                self.line(&format!("{nu_over_s},"));
                self.line(&inv_s);
                self.depth -= 1;
                self.line(");");
            }
        }
    }

    fn let_(&mut self, dst: Local, rhs: &Rhs, next: Option<&Stmt>) {
        match rhs {
            Rhs::Load(Place::Measured(k)) => {
                let y = self.measured(*k);
                self.inline.insert(dst, (y, ATOM));
                return;
            }
            Rhs::Load(Place::Dt) => {
                self.inline.insert(dst, ("dt".to_owned(), ATOM));
                return;
            }
            _ => {}
        }
        let value = self.rhs(rhs);
        if let (Rhs::Binary(op, ..), true) = (rhs, self.inlined_into_next(dst, rhs, next)) {
            self.inline.insert(dst, (value, precedence(*op)));
            return;
        }
        let name = &self.locals[dst.index()];
        let text = format!("const {} {name} = {value};", self.names.scalar());
        let unused = (self.uses[dst.index()] == 0).then(|| format!("(void){name};"));
        self.line(&text);
        // Computed and never read (the IR keeps it; rustc and gcc drop it alike).
        if let Some(unused) = unused {
            self.line(&unused);
        }
    }

    fn measured(&self, k: usize) -> String {
        match self.f.kind {
            FunctionKind::Vector { .. } => format!("y[{k}]"),
            _ => "y".to_owned(),
        }
    }

    fn rhs(&self, rhs: &Rhs) -> String {
        match rhs {
            Rhs::Copy(o) => self.operand(o),
            Rhs::Load(p) => self.place(p),
            Rhs::Neg(a) => format!("-{}", self.operand_in(a, ATOM)),
            Rhs::Binary(op, a, b) => {
                let p = precedence(*op);
                let (a, b) = (self.operand_in(a, p), self.operand_in(b, p + 1));
                let op = match op {
                    BinOp::Add => "+",
                    BinOp::Sub => "-",
                    BinOp::Mul => "*",
                    BinOp::Div => "/",
                };
                format!("{a} {op} {b}")
            }
            Rhs::Call(func, a) => format!("{}({})", self.func(*func), self.operand(a)),
            Rhs::Select(c, a, b) => {
                let (c, a, b) = (self.cond(c), self.operand(a), self.operand(b));
                format!("({c}) ? {a} : {b}")
            }
        }
    }

    /// The `<math.h>` function of the scalar type.
    fn func(&self, f: Func) -> String {
        let f64_name = match f {
            Func::Sqrt => "sqrt",
            Func::Sin => "sin",
            Func::Cos => "cos",
            Func::Tan => "tan",
            Func::Exp => "exp",
            Func::Ln => "log",
        };
        match self.precision {
            Precision::F64 => f64_name.to_owned(),
            Precision::F32 => format!("{f64_name}f"),
        }
    }

    fn zero(&self) -> String {
        scalar_text(0.0, self.precision)
    }

    fn cond(&self, c: &Cond) -> String {
        match c {
            Cond::NotFinite(o) => format!("!isfinite({})", self.operand(o)),
            Cond::NotPositiveFinite(o) => {
                let o = self.operand_in(o, ATOM);
                format!("!({o} > {} && isfinite({o}))", self.zero())
            }
            Cond::PositiveFinite(o) => {
                let o = self.operand_in(o, ATOM);
                format!("{o} > {} && isfinite({o})", self.zero())
            }
            Cond::Greater(a, b) => {
                format!("{} > {}", self.operand_in(a, SUM), self.operand_in(b, SUM))
            }
            Cond::Outside(y, b) => {
                let (y, b) = (self.operand_in(y, SUM), self.operand_in(b, ATOM));
                format!("!({y} <= {b} && {y} >= -{b})")
            }
            Cond::NotWithin(a, b) => {
                let (a, b) = (self.operand_in(a, SUM), self.operand_in(b, SUM));
                format!("!({a} >= {} && {a} <= {b})", self.zero())
            }
            Cond::RowDisabled(row) => format!(
                "!{}(f->rows, {})",
                self.names.item("bit"),
                self.names.row(self.lf, *row)
            ),
            Cond::Inhibiting => format!("{}(f)", self.names.item("inhibiting")),
            Cond::Inhibited(i) => format!("{}(f->inhibit, {i}u)", self.names.item("bit")),
        }
    }

    fn exit(&mut self, exit: &Exit, values: &[Operand], tail: bool) {
        let code = match exit {
            Exit::Accept { .. } => self.names.accepted(),
            Exit::Reject(r) => self.names.reject(*r),
        };
        let accepted = match exit {
            Exit::Accept { nu, s } => Some((self.operand(nu), self.operand(s))),
            Exit::Reject(_) => None,
        };
        match self.exit_to.last().cloned().unwrap_or(ExitTo::Return) {
            ExitTo::Return => {
                if let Some((nu, s)) = accepted {
                    self.nest("if (innovation) ", "}", |p| {
                        p.line(&format!("innovation->nu = {nu};"));
                        p.line(&format!("innovation->s = {s};"));
                    });
                }
                self.line(&format!("return {code};"));
            }
            ExitTo::RowScope {
                slot,
                outputs,
                label,
            } => {
                self.line(&format!("result[{slot}] = {code};"));
                if let Some((nu, s)) = accepted {
                    self.nest("if (innovation) ", "}", |p| {
                        p.line(&format!("innovation[{slot}].nu = {nu};"));
                        p.line(&format!("innovation[{slot}].s = {s};"));
                    });
                }
                for (l, v) in outputs.iter().zip(values) {
                    let v = self.operand(v);
                    let line = format!("{} = {v};", self.output_place(*l));
                    self.line(&line);
                }
                if !tail {
                    self.line(&format!("goto {label};"));
                }
            }
        }
    }

    /// `{ … }` setting `result[slot]` and the scope's outputs (declared before it, visible
    /// after it), with a label after it when an exit inside it is not its last statement.
    fn row_scope(&mut self, slot: usize, outputs: &[Local], groups: &[usize], body: &[Stmt]) {
        self.scopes += 1;
        let label = format!("row{slot}_end{}", self.scopes);
        let grouped = groups.iter().sum::<usize>() == outputs.len() && !groups.contains(&0);
        if grouped && !outputs.is_empty() {
            self.declare_arrays(outputs, groups);
        } else if !outputs.is_empty() {
            let names: Vec<&str> = outputs
                .iter()
                .map(|l| self.locals[l.index()].as_str())
                .collect();
            let decl = format!("{} {};", self.names.scalar(), names.join(", "));
            self.line(&decl);
        }
        self.exit_to.push(ExitTo::RowScope {
            slot,
            outputs: outputs.to_vec(),
            label: label.clone(),
        });
        self.nest("", "}", |p| p.list(body, true));
        self.exit_to.pop();
        if jumps_out(body) {
            self.line(&format!("{label}:;"));
        }
    }

    /// A row scope's outputs as one `volatile` array per group, named after the group's
    /// first output without its last index (`gain_u0_0` … → `gain_u0[19]`).
    fn declare_arrays(&mut self, outputs: &[Local], groups: &[usize]) {
        let taken: HashSet<&str> = self.locals.iter().map(String::as_str).collect();
        let mut arrays = Vec::new();
        let mut rest = outputs;
        for &len in groups {
            let (group, tail) = rest.split_at(len);
            rest = tail;
            let first = &self.locals[group[0].index()];
            let mut name = first
                .rsplit_once('_')
                .map_or_else(|| format!("{first}_out"), |(stem, _)| stem.to_owned());
            while taken.contains(name.as_str()) || arrays.iter().any(|(n, _)| *n == name) {
                name.push('_');
            }
            arrays.push((name, group));
        }
        let mut decls = Vec::new();
        for (name, group) in arrays {
            for (k, l) in group.iter().enumerate() {
                self.memory.insert(*l, (name.clone(), k));
            }
            decls.push(format!("{name}[{}]", group.len()));
        }
        self.line(&format!(
            "volatile {} {};",
            self.names.scalar(),
            decls.join(", ")
        ));
    }

    /// Where an exit writes row output `l`: its array element, or its local.
    fn output_place(&self, l: Local) -> String {
        match self.memory.get(&l) {
            Some((array, index)) => format!("{array}[{index}]"),
            None => self.locals[l.index()].clone(),
        }
    }

    fn call_row(&mut self, slot: usize, row: usize) {
        let f = &self.ir.rows[row];
        let inputs = if f.reads_inputs { ", inputs" } else { "" };
        let call = format!(
            "{}(f, y[{slot}]{inputs}, innovation ? &innovation[{slot}] : 0)",
            self.names.function(f)
        );
        let on = format!(
            "{}(f->rows, {})",
            self.names.item("bit"),
            self.names.row(self.lf, row)
        );
        let disabled = self.names.reject(crate::ir::Reject::Disabled);
        self.line(&format!("result[{slot}] = {on}"));
        self.depth += 1;
        self.line(&format!("? {call}"));
        self.line(&format!(": {disabled};"));
        self.depth -= 1;
    }

    fn place(&self, p: &Place) -> String {
        match *p {
            Place::State(i) => format!("f->x[{i}]"),
            Place::Cov(k) => format!("f->p[{k}]"),
            Place::Param(param) => {
                format!(
                    "f->params.{}",
                    crate::emit::param_field(&self.lf.spec, param)
                )
            }
            Place::Input(k) => self.input(k),
            Place::Measured(k) => self.measured(k),
            Place::Dt => "dt".to_owned(),
            Place::Since => "f->since_accepted".to_owned(),
            Place::Resets => "f->prediction_resets".to_owned(),
        }
    }

    fn input(&self, k: usize) -> String {
        let spec = &self.lf.spec;
        let offsets = spec.input_offsets();
        for (u, &off) in spec.inputs.iter().zip(&offsets) {
            if k >= off && k < off + u.ty.len() {
                if u.ty == estimator_spec::model::Type::Scalar {
                    return format!("inputs->{}", u.name);
                }
                return format!("inputs->{}[{}]", u.name, k - off);
            }
        }
        self.zero()
    }

    /// An operand where any expression fits (a statement's right-hand side, an argument).
    fn operand(&self, o: &Operand) -> String {
        self.operand_in(o, 0)
    }

    /// An operand where only expressions of precedence `min` or more fit unparenthesised.
    fn operand_in(&self, o: &Operand, min: u8) -> String {
        match o {
            Operand::Local(l) if !self.cached.contains(l) && self.memory.contains_key(l) => {
                let (array, index) = &self.memory[l];
                format!("{array}[{index}]")
            }
            Operand::Local(l) => match self.inline.get(l) {
                Some((expr, p)) if *p >= min => expr.clone(),
                Some((expr, _)) => format!("({expr})"),
                None => self.locals[l.index()].clone(),
            },
            Operand::Const(v) => {
                let lit = scalar_text(*v, self.precision);
                if lit.starts_with('-') && min > 0 {
                    format!("({lit})")
                } else {
                    lit
                }
            }
        }
    }
}

/// Whether a row scope's body leaves it other than by its last statement (an exit in a
/// branch or a block, or before the end), so the scope needs a label to jump to.
fn jumps_out(body: &[Stmt]) -> bool {
    fn any_exit(list: &[Stmt]) -> bool {
        list.iter().any(|s| match s {
            Stmt::Exit { .. } => true,
            Stmt::RowScope { .. } => false,
            other => other.nested().into_iter().any(any_exit),
        })
    }
    let (last, rest) = match body.split_last() {
        Some(split) => split,
        None => return false,
    };
    any_exit(rest) || (!matches!(last, Stmt::Exit { .. }) && any_exit(std::slice::from_ref(last)))
}

/// A constant of the target precision: its value rounded to it, in the shortest form that
/// reads back as that value (`0.1f` in f32; `INFINITY`, `NAN` for the non-finite), so the
/// C compiler rounds it to the same value as rustc and the interpreter.
pub(super) fn scalar_text(v: f64, precision: Precision) -> String {
    let rounded = match precision {
        Precision::F64 => v,
        Precision::F32 => f64::from(v as f32),
    };
    if rounded.is_nan() {
        return "NAN".to_owned();
    }
    if rounded.is_infinite() {
        return if rounded > 0.0 {
            "INFINITY"
        } else {
            "-INFINITY"
        }
        .to_owned();
    }
    let mut s = String::new();
    match precision {
        Precision::F64 => {
            let _ = write!(s, "{rounded:?}");
        }
        Precision::F32 => {
            let _ = write!(s, "{:?}f", rounded as f32);
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Constants read back as the value Rust rounds them to, in both precisions.
    #[test]
    fn constants_print_in_the_shortest_form_that_reads_back() {
        for v in [
            0.1,
            -0.5,
            1e-5,
            1e300,
            3.0,
            -0.0,
            5e-324,
            1.0 / 3.0,
            16777217.0,
        ] {
            let t = scalar_text(v, Precision::F64);
            assert_eq!(t.parse::<f64>().map(f64::to_bits), Ok(v.to_bits()), "{t}");
            if !(v as f32).is_finite() {
                continue; // refused before printing (`check_constants`)
            }
            let t = scalar_text(v, Precision::F32);
            let body = t.strip_suffix('f').expect("f32 constants end in f");
            let expected = (v as f32).to_bits();
            assert_eq!(body.parse::<f32>().map(f32::to_bits), Ok(expected), "{t}");
        }
        assert_eq!(scalar_text(0.1, Precision::F32), "0.1f");
        assert_eq!(scalar_text(f64::INFINITY, Precision::F32), "INFINITY");
        assert_eq!(scalar_text(-f64::INFINITY, Precision::F64), "-INFINITY");
        assert_eq!(scalar_text(3.0, Precision::F64), "3.0");
    }
}
