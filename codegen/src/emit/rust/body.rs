//! Function bodies: IR statements printed as Rust text, one statement each, in IR order,
//! formatted as they are written (4 spaces a level; the module around them goes through
//! prettyplease, the bodies — nearly all of the text — need not be parsed again).
//!
//! A local read once, by the next statement of its list, is written into that statement
//! (`self.cov.p[4] -= u1 * k3;`) — a pure operation moved to where it is read computes the
//! same bits. Long lists are split into blocks of [`CHUNK`] `let`s returning the
//! locals read after them: rustc nests one debug scope per `let`, and thousands in a row
//! overflowed its debug-info emission for the 40-state filter.

use std::collections::HashMap;

use proc_macro2::{Literal, TokenStream};
use quote::quote;

use super::names::Namer;
use super::Precision;
use crate::ir::Reject;
use crate::ir::{
    BinOp, Cond, Exit, FilterIr, Function, FunctionKind, Local, Operand, Place, Rhs, Stmt,
};
use crate::lower::LoweredFilter;
use crate::sym::Func;

/// Statements per block in long lists.
const CHUNK: usize = 192;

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
    /// `break 'row<slot>` out of a vector update's row scope, whose outputs come in
    /// groups of these lengths.
    RowScope(usize, Vec<usize>),
}

/// Prints the statements of one function.
pub(super) struct BodyPrinter<'a> {
    pub(super) lf: &'a LoweredFilter,
    ir: &'a FilterIr,
    pub(super) precision: Precision,
    f: &'a Function,
    names: Vec<String>,
    /// Locals printed as an expression instead of a name (`y`, `y[1]`, `dt`, inlined
    /// operations), with the expression's precedence.
    inline: HashMap<Local, (String, u8)>,
    uses: Vec<usize>,
    /// Pre-order position of the last statement reading each local.
    last_use: Vec<usize>,
    position: usize,
    exit_to: Vec<ExitTo>,
    out: String,
    depth: usize,
}

impl<'a> BodyPrinter<'a> {
    pub(super) fn new(
        lf: &'a LoweredFilter,
        ir: &'a FilterIr,
        namer: &'a Namer,
        precision: Precision,
        f: &'a Function,
    ) -> Self {
        let names = unique_names(f.locals.iter().map(|n| namer.local(n, lf)).collect());
        let mut p = BodyPrinter {
            lf,
            ir,
            precision,
            f,
            names,
            inline: HashMap::new(),
            uses: vec![0; f.locals.len()],
            last_use: vec![0; f.locals.len()],
            position: 0,
            exit_to: vec![ExitTo::Return],
            out: String::new(),
            depth: 0,
        };
        let mut pos = 0;
        p.scan(&f.body, &mut pos);
        p
    }

    /// The function's statements, one per line, indented from column 0.
    pub(super) fn body(mut self) -> String {
        let f = self.f;
        match f.kind {
            FunctionKind::Vector { measurement, .. } => {
                let n = self.lf.measurement_rows(measurement);
                self.line(&format!(
                    "let mut results: [Result<Innovation, Reject>; {n}] = [Err(Reject::Disabled); {n}];"
                ));
                self.list(&f.body, false);
                self.line("results");
            }
            _ => self.list(&f.body, true),
        }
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

    /// Counts every local's reads and the pre-order position of its last one.
    fn scan(&mut self, list: &[Stmt], pos: &mut usize) {
        for stmt in list {
            *pos += 1;
            for o in stmt.operands() {
                if let Operand::Local(l) = o {
                    self.uses[l.index()] += 1;
                    self.last_use[l.index()] = self.last_use[l.index()].max(*pos);
                }
            }
            for inner in stmt.nested() {
                self.scan(inner, pos);
            }
        }
    }

    /// A statement list; `tail` when its last [`Stmt::Exit`] is the value of the list.
    fn list(&mut self, list: &[Stmt], tail: bool) {
        let chunks = self.chunks(list);
        if chunks.len() == 1 {
            return self.run(list, tail);
        }
        let last = chunks.len() - 1;
        for (c, chunk) in chunks.into_iter().enumerate() {
            if c == last {
                self.run(chunk, tail);
                continue;
            }
            // The chunk is printed first (into a buffer) to know what it leaves live.
            let outer = std::mem::take(&mut self.out);
            self.depth += 1;
            self.run(chunk, false);
            self.depth -= 1;
            let body = std::mem::replace(&mut self.out, outer);
            let end = self.position;
            let live: Vec<String> = defined(chunk)
                .into_iter()
                .filter(|l| !self.inline.contains_key(l) && self.last_use[l.index()] > end)
                .map(|l| format!("{},", self.names[l.index()]))
                .collect();
            if live.is_empty() {
                self.line("{");
                self.out.push_str(&body);
                self.line("}");
            } else {
                let tuple = format!("({})", live.join(" "));
                self.line(&format!("let {tuple} = {{"));
                self.out.push_str(&body);
                self.depth += 1;
                self.line(&tuple);
                self.depth -= 1;
                self.line("};");
            }
        }
    }

    /// `list` cut after every [`CHUNK`]th statement that prints a `let` (statements that
    /// bind nothing, like the covariance updates, do not open debug scopes).
    fn chunks<'s>(&self, list: &'s [Stmt]) -> Vec<&'s [Stmt]> {
        let mut chunks = Vec::new();
        let (mut start, mut lets) = (0, 0);
        for (k, stmt) in list.iter().enumerate() {
            lets += usize::from(self.prints_let(stmt, list.get(k + 1)));
            if lets == CHUNK {
                chunks.push(&list[start..=k]);
                (start, lets) = (k + 1, 0);
            }
        }
        if start < list.len() || chunks.is_empty() {
            chunks.push(&list[start..]);
        }
        chunks
    }

    /// Whether `stmt`, followed by `next`, is printed as a `let`.
    fn prints_let(&self, stmt: &Stmt, next: Option<&Stmt>) -> bool {
        match stmt {
            Stmt::Let { dst, rhs, .. } => {
                alias(rhs).is_none() && !self.inlined_into_next(*dst, rhs, next)
            }
            Stmt::RowScope { .. } => true,
            _ => false,
        }
    }

    /// A product or sum read once, by the next statement, is written into it.
    fn inlined_into_next(&self, dst: Local, rhs: &Rhs, next: Option<&Stmt>) -> bool {
        let read_next = next
            .is_some_and(|n| n.operands().contains(&Operand::Local(dst)) && n.nested().is_empty());
        matches!(rhs, Rhs::Binary(..)) && self.uses[dst.index()] == 1 && read_next
    }

    fn run(&mut self, list: &[Stmt], tail: bool) {
        for (k, stmt) in list.iter().enumerate() {
            let next = list.get(k + 1);
            let is_tail = tail && k + 1 == list.len();
            self.stmt(stmt, next, is_tail);
        }
    }

    fn stmt(&mut self, stmt: &Stmt, next: Option<&Stmt>, tail: bool) {
        self.position += 1;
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
                    self.nest(&format!("if {cond} "), "}", |p| p.list(then, false));
                } else {
                    self.nest(&format!("if {cond} "), "} else {", |p| p.list(then, false));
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
                let args = [
                    "&mut self.state.x".to_owned(),
                    "&mut self.cov.p".to_owned(),
                    "LAYOUT".to_owned(),
                    format!("&[{}]", u.join(", ")),
                    "&mut [0.0; N_STATES]".to_owned(),
                    self.operand(nu_over_s),
                    self.operand(inv_s),
                    "&self.inhibit.bits".to_owned(),
                    "&RENORMALIZE".to_owned(),
                ];
                self.line("estimator_core::correct::correct_masked(");
                self.depth += 1;
                for a in args {
                    self.line(&format!("{a},"));
                }
                self.depth -= 1;
                self.line(");");
            }
        }
    }

    fn let_(&mut self, dst: Local, rhs: &Rhs, next: Option<&Stmt>) {
        if let Some(alias) = alias(rhs) {
            let alias = match alias {
                Alias::Measured(k) => self.measured(k),
                Alias::Dt => "dt".to_owned(),
            };
            self.inline.insert(dst, (alias, ATOM));
            return;
        }
        let value = self.rhs(rhs);
        if let (Rhs::Binary(op, ..), true) = (rhs, self.inlined_into_next(dst, rhs, next)) {
            self.inline.insert(dst, (value, precedence(*op)));
            return;
        }
        let name = &self.names[dst.index()];
        let text = format!("let {name}: Scalar = {value};");
        self.line(&text);
    }

    fn measured(&self, k: usize) -> String {
        match self.f.kind {
            FunctionKind::Vector { .. } => format!("y[{k}]"),
            _ => "y".to_owned(),
        }
    }

    fn rhs(&mut self, rhs: &Rhs) -> String {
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
            Rhs::Call(f, a) => format!(
                "estimator_core::math::{}({})",
                self.func(*f),
                self.operand(a)
            ),
            Rhs::Select(c, a, b) => {
                let (c, a, b) = (self.cond(c), self.operand(a), self.operand(b));
                format!("if {c} {{ {a} }} else {{ {b} }}")
            }
        }
    }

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

    fn cond(&mut self, c: &Cond) -> String {
        match c {
            Cond::NotFinite(o) => format!("!{}.is_finite()", self.operand_in(o, ATOM)),
            Cond::NotPositiveFinite(o) => {
                let o = self.operand_in(o, ATOM);
                format!("!({o} > 0.0 && {o}.is_finite())")
            }
            Cond::PositiveFinite(o) => {
                let o = self.operand_in(o, ATOM);
                format!("{o} > 0.0 && {o}.is_finite()")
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
                format!("!({a} >= 0.0 && {a} <= {b})")
            }
            Cond::RowDisabled(row) => {
                let v = super::module::row_variant(&self.lf.rows[*row].name);
                format!("!self.rows.contains(Row::{v})")
            }
            Cond::Inhibiting => "!self.inhibit.is_empty()".to_owned(),
            Cond::Inhibited(i) => format!("self.inhibit.contains({i}usize)"),
        }
    }

    fn exit(&mut self, exit: &Exit, values: &[Operand], tail: bool) {
        let result = match exit {
            Exit::Accept { nu, s } => {
                let (nu, s) = (self.operand(nu), self.operand(s));
                format!("Ok(Innovation {{ nu: {nu}, s: {s} }})")
            }
            Exit::Reject(r) => format!("Err(Reject::{})", reject_name(*r)),
        };
        match self.exit_to.last().cloned().unwrap_or(ExitTo::Return) {
            ExitTo::Return if tail => self.line(&result),
            ExitTo::Return => self.line(&format!("return {result};")),
            ExitTo::RowScope(slot, groups) => {
                let value = self.scope_value(result, values, &groups);
                if tail {
                    self.line(&value);
                } else {
                    self.line(&format!("break 'row{slot} {value};"));
                }
            }
        }
    }

    /// `(result, [u…], [k…])`: a row scope's value, its outputs in `groups` (the bare
    /// result when it has none).
    fn scope_value(&mut self, result: String, values: &[Operand], groups: &[usize]) -> String {
        if groups.is_empty() {
            return result;
        }
        let mut parts = vec![result];
        let mut rest = values;
        for &len in groups {
            let (group, tail) = rest.split_at(len.min(rest.len()));
            rest = tail;
            if group.iter().all(|o| *o == Operand::Const(0.0)) {
                parts.push(format!("[0.0; {len}]"));
            } else {
                let items: Vec<String> = group.iter().map(|o| self.operand(o)).collect();
                parts.push(format!("[{}]", items.join(", ")));
            }
        }
        format!("({})", parts.join(", "))
    }

    fn row_scope(&mut self, slot: usize, outputs: &[Local], groups: &[usize], body: &[Stmt]) {
        self.exit_to.push(ExitTo::RowScope(slot, groups.to_vec()));
        if groups.is_empty() {
            let head = format!("results[{slot}] = 'row{slot}: ");
            self.nest(&head, "};", |p| p.list(body, true));
        } else {
            self.row_scope_with_outputs(slot, outputs, groups, body);
        }
        self.exit_to.pop();
    }

    /// `let (result, [u…], [k…]) = 'row: { … };`, then the result into `results`.
    fn row_scope_with_outputs(
        &mut self,
        slot: usize,
        outputs: &[Local],
        groups: &[usize],
        body: &[Stmt],
    ) {
        let mut patterns = vec![format!("result{slot}")];
        let mut types = vec!["Result<Innovation, Reject>".to_owned()];
        let mut rest = outputs;
        for &len in groups {
            let (group, tail) = rest.split_at(len.min(rest.len()));
            rest = tail;
            let names: Vec<&str> = group
                .iter()
                .map(|l| self.names[l.index()].as_str())
                .collect();
            patterns.push(format!("[{}]", names.join(", ")));
            types.push(format!("[Scalar; {len}]"));
        }
        self.line("let (");
        self.depth += 1;
        for p in &patterns {
            self.line(&format!("{p},"));
        }
        self.depth -= 1;
        let head = format!("): ({}) = 'row{slot}: ", types.join(", "));
        self.nest(&head, "};", |p| p.list(body, true));
        self.line(&format!("results[{slot}] = result{slot};"));
    }

    fn call_row(&mut self, slot: usize, row: usize) {
        let r = &self.lf.rows[row];
        let v = super::module::row_variant(&r.name);
        let y = self.measured(slot);
        let call = if self.ir.rows[row].reads_inputs {
            format!("self.update_{}({y}, inputs)", r.name)
        } else {
            format!("self.update_{}({y})", r.name)
        };
        self.nest(
            &format!("results[{slot}] = if self.rows.contains(Row::{v}) "),
            "} else {",
            |p| p.line(&call),
        );
        self.depth += 1;
        self.line("Err(Reject::Disabled)");
        self.depth -= 1;
        self.line("};");
    }

    fn place(&self, p: &Place) -> String {
        match *p {
            Place::State(i) => format!("self.state.x[{i}]"),
            Place::Cov(k) => format!("self.cov.p[{k}]"),
            Place::Param(param) => {
                format!(
                    "self.params.{}",
                    crate::emit::param_field(&self.lf.spec, param)
                )
            }
            Place::Input(k) => self.input(k),
            Place::Measured(k) => self.measured(k),
            Place::Dt => "dt".to_owned(),
            Place::Since => "self.since_accepted".to_owned(),
            Place::Resets => "self.prediction_resets".to_owned(),
        }
    }

    fn input(&self, k: usize) -> String {
        let spec = &self.lf.spec;
        let offsets = spec.input_offsets();
        for (u, &off) in spec.inputs.iter().zip(&offsets) {
            if k >= off && k < off + u.ty.len() {
                if u.ty == estimator_spec::model::Type::Scalar {
                    return format!("inputs.{}", u.name);
                }
                return format!("inputs.{}[{}]", u.name, k - off);
            }
        }
        "0.0".to_owned()
    }

    /// An operand where any expression fits (a statement's right-hand side, an argument).
    fn operand(&self, o: &Operand) -> String {
        self.operand_in(o, 0)
    }

    /// An operand where only expressions of precedence `min` or more fit unparenthesised.
    fn operand_in(&self, o: &Operand, min: u8) -> String {
        match o {
            Operand::Local(l) => match self.inline.get(l) {
                Some((expr, p)) if *p >= min => expr.clone(),
                Some((expr, _)) => format!("({expr})"),
                None => self.names[l.index()].clone(),
            },
            Operand::Const(v) => {
                let lit = scalar_text(*v, self.precision);
                if *v < 0.0 && min > 0 {
                    format!("({lit})")
                } else {
                    lit
                }
            }
        }
    }
}

/// One identifier per local, unique in the function: no `let` shadows another, so a name
/// always means the one local it was given to (`P3_7` reloaded after a store is `P3_7_2`).
fn unique_names(bases: Vec<String>) -> Vec<String> {
    let all: std::collections::HashSet<&str> = bases.iter().map(String::as_str).collect();
    let mut taken: std::collections::HashSet<String> = std::collections::HashSet::new();
    let mut out = Vec::with_capacity(bases.len());
    for base in &bases {
        let mut name = base.clone();
        let mut n = 1;
        while taken.contains(&name) || (n > 1 && all.contains(name.as_str())) {
            n += 1;
            name = format!("{base}_{n}");
        }
        taken.insert(name.clone());
        out.push(name);
    }
    out
}

/// A constant of the target precision: its value rounded to it, written in the shortest
/// form that parses back to that value (so the interpreter's `Scalar::from_f64` agrees).
pub(super) fn scalar_text(v: f64, precision: Precision) -> String {
    let rounded = match precision {
        Precision::F64 => v,
        Precision::F32 => f64::from(v as f32),
    };
    if rounded.is_nan() {
        "Scalar::NAN".to_owned()
    } else if rounded == f64::INFINITY {
        "Scalar::INFINITY".to_owned()
    } else if rounded == f64::NEG_INFINITY {
        "Scalar::NEG_INFINITY".to_owned()
    } else {
        match precision {
            Precision::F64 => Literal::f64_unsuffixed(v).to_string(),
            Precision::F32 => Literal::f32_unsuffixed(v as f32).to_string(),
        }
    }
}

/// [`scalar_text`] as tokens, for the module's tables.
pub(super) fn scalar_literal(v: f64, precision: Precision) -> TokenStream {
    let text = scalar_text(v, precision);
    text.parse().unwrap_or_else(|_| quote!(Scalar::NAN))
}

fn reject_name(r: Reject) -> &'static str {
    match r {
        Reject::NonFiniteMeasurement => "NonFiniteMeasurement",
        Reject::OutOfRange => "OutOfRange",
        Reject::NonPositiveVariance => "NonPositiveVariance",
        Reject::Gate => "Gate",
        Reject::Disabled => "Disabled",
        Reject::NegativeVariance => "NegativeVariance",
    }
}

/// The locals a list binds for the statements after it.
/// A load printed as an expression wherever it is read, never bound.
enum Alias {
    Measured(usize),
    Dt,
}

fn alias(rhs: &Rhs) -> Option<Alias> {
    match rhs {
        Rhs::Load(Place::Measured(k)) => Some(Alias::Measured(*k)),
        Rhs::Load(Place::Dt) => Some(Alias::Dt),
        _ => None,
    }
}

fn defined(list: &[Stmt]) -> Vec<Local> {
    let mut out = Vec::new();
    for stmt in list {
        match stmt {
            Stmt::Let { dst, .. } => out.push(*dst),
            Stmt::RowScope { outputs, .. } => out.extend(outputs.iter().copied()),
            _ => {}
        }
    }
    out
}
