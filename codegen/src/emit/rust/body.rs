//! Function bodies: IR statements printed as Rust, one statement each, in IR order.
//!
//! A local read once, by the next statement of its list, is written into that statement
//! (`self.cov.p[4] -= u1 * k3;`) — a pure operation moved to where it is read computes the
//! same bits. Long lists are split into blocks of [`CHUNK`] statements returning the
//! locals read after them: rustc nests one debug scope per `let`, and thousands in a row
//! overflowed its debug-info emission for the 40-state filter.

use std::collections::HashMap;

use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::{format_ident, quote};

use super::names::Namer;
use super::Precision;
use crate::ir::{BinOp, Cond, Exit, Function, FunctionKind, Local, Operand, Place, Rhs, Stmt};
use crate::ir::{ParamRef, Reject};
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
#[derive(Clone, Copy)]
enum ExitTo {
    /// `return` from a row function.
    Return,
    /// `break 'row<slot>` out of a vector update's row scope.
    RowScope(usize),
}

/// Prints the statements of one function.
pub(super) struct BodyPrinter<'a> {
    pub(super) lf: &'a LoweredFilter,
    pub(super) precision: Precision,
    f: &'a Function,
    names: Vec<Ident>,
    /// Locals printed as an expression instead of a name (`y`, `y[1]`, `dt`, inlined
    /// operations), with the expression's precedence.
    inline: HashMap<Local, (TokenStream, u8)>,
    uses: Vec<usize>,
    /// Pre-order position of the last statement reading each local.
    last_use: Vec<usize>,
    position: usize,
    exit_to: Vec<ExitTo>,
}

impl<'a> BodyPrinter<'a> {
    pub(super) fn new(
        lf: &'a LoweredFilter,
        namer: &'a Namer,
        precision: Precision,
        f: &'a Function,
    ) -> Self {
        let names = unique_names(f.locals.iter().map(|n| namer.local(n, lf)).collect());
        let mut p = BodyPrinter {
            lf,
            precision,
            f,
            names,
            inline: HashMap::new(),
            uses: vec![0; f.locals.len()],
            last_use: vec![0; f.locals.len()],
            position: 0,
            exit_to: vec![ExitTo::Return],
        };
        let mut pos = 0;
        p.scan(&f.body, &mut pos);
        p
    }

    /// The function's statements.
    pub(super) fn body(mut self) -> TokenStream {
        let f = self.f;
        let stmts = self.list(&f.body, true);
        match f.kind {
            FunctionKind::Vector { measurement, .. } => {
                let n = Literal::usize_unsuffixed(self.lf.measurement_rows(measurement));
                quote! {
                    let mut results: [Result<Innovation, Reject>; #n] = [Err(Reject::Disabled); #n];
                    #stmts
                    results
                }
            }
            _ => stmts,
        }
    }

    /// Counts every local's reads and the pre-order position of its last one.
    fn scan(&mut self, list: &[Stmt], pos: &mut usize) {
        for stmt in list {
            *pos += 1;
            for o in stmt_operands(stmt) {
                if let Operand::Local(l) = o {
                    self.uses[l.index()] += 1;
                    self.last_use[l.index()] = self.last_use[l.index()].max(*pos);
                }
            }
            for inner in nested(stmt) {
                self.scan(inner, pos);
            }
        }
    }

    /// A statement list; `tail` when its last [`Stmt::Exit`] is the value of the list.
    fn list(&mut self, list: &[Stmt], tail: bool) -> TokenStream {
        if list.len() <= CHUNK {
            return self.run(list, tail);
        }
        let mut out = TokenStream::new();
        let chunks: Vec<&[Stmt]> = list.chunks(CHUNK).collect();
        let last = chunks.len() - 1;
        for (c, chunk) in chunks.into_iter().enumerate() {
            if c == last {
                out.extend(self.run(chunk, tail));
                continue;
            }
            let body = self.run(chunk, false);
            let end = self.position;
            let live: Vec<&Ident> = defined(chunk)
                .into_iter()
                .filter(|l| !self.inline.contains_key(l) && self.last_use[l.index()] > end)
                .map(|l| &self.names[l.index()])
                .collect();
            if live.is_empty() {
                out.extend(quote!({ #body }));
            } else {
                out.extend(quote! {
                    let (#(#live,)*) = {
                        #body
                        (#(#live,)*)
                    };
                });
            }
        }
        out
    }

    fn run(&mut self, list: &[Stmt], tail: bool) -> TokenStream {
        let mut out = TokenStream::new();
        for (k, stmt) in list.iter().enumerate() {
            let next = list.get(k + 1);
            let is_tail = tail && k + 1 == list.len();
            out.extend(self.stmt(stmt, next, is_tail));
        }
        out
    }

    fn stmt(&mut self, stmt: &Stmt, next: Option<&Stmt>, tail: bool) -> TokenStream {
        self.position += 1;
        match stmt {
            Stmt::Let { dst, rhs, .. } => self.let_(*dst, rhs, next),
            Stmt::Store { place, value } => {
                let (place, value) = (self.place(place), self.operand(value));
                quote!(#place = #value;)
            }
            Stmt::Update { place, op, value } => {
                let place = self.place(place);
                let value = self.operand(value);
                match op {
                    BinOp::Add => quote!(#place += #value;),
                    BinOp::Sub => quote!(#place -= #value;),
                    BinOp::Mul => quote!(#place *= #value;),
                    BinOp::Div => quote!(#place /= #value;),
                }
            }
            Stmt::Block(inner) => {
                let inner = self.list(inner, false);
                quote!({ #inner })
            }
            Stmt::If {
                cond,
                then,
                otherwise,
            } => {
                let cond = self.cond(cond);
                let then = self.list(then, false);
                if otherwise.is_empty() {
                    quote!(if #cond { #then })
                } else {
                    let otherwise = self.list(otherwise, false);
                    quote!(if #cond { #then } else { #otherwise })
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
                let u: Vec<TokenStream> = u.iter().map(|o| self.operand(o)).collect();
                let (nos, inv) = (self.operand(nu_over_s), self.operand(inv_s));
                quote! {
                    estimator_core::correct::correct_masked(
                        &mut self.state.x, &mut self.cov.p, LAYOUT, &[#(#u),*],
                        &mut [0.0; N_STATES], #nos, #inv, &self.inhibit.bits, &RENORMALIZE,
                    );
                }
            }
        }
    }

    fn let_(&mut self, dst: Local, rhs: &Rhs, next: Option<&Stmt>) -> TokenStream {
        let alias = match rhs {
            Rhs::Load(Place::Measured(k)) => Some(self.measured(*k)),
            Rhs::Load(Place::Dt) => Some(quote!(dt)),
            _ => None,
        };
        if let Some(alias) = alias {
            self.inline.insert(dst, (alias, ATOM));
            return TokenStream::new();
        }
        let value = self.rhs(rhs);
        let read_next = next.is_some_and(|n| {
            stmt_operands(n).contains(&Operand::Local(dst)) && nested(n).is_empty()
        });
        if let (Rhs::Binary(op, ..), 1, true) = (rhs, self.uses[dst.index()], read_next) {
            self.inline.insert(dst, (value, precedence(*op)));
            return TokenStream::new();
        }
        let name = &self.names[dst.index()];
        quote!(let #name: Scalar = #value;)
    }

    fn measured(&self, k: usize) -> TokenStream {
        match self.f.kind {
            FunctionKind::Vector { .. } => {
                let k = Literal::usize_unsuffixed(k);
                quote!(y[#k])
            }
            _ => quote!(y),
        }
    }

    fn rhs(&mut self, rhs: &Rhs) -> TokenStream {
        match rhs {
            Rhs::Copy(o) => self.operand(o),
            Rhs::Load(p) => self.place(p),
            Rhs::Neg(a) => {
                let a = self.operand_in(a, ATOM);
                quote!(-#a)
            }
            Rhs::Binary(op, a, b) => {
                let p = precedence(*op);
                let (a, b) = (self.operand_in(a, p), self.operand_in(b, p + 1));
                match op {
                    BinOp::Add => quote!(#a + #b),
                    BinOp::Sub => quote!(#a - #b),
                    BinOp::Mul => quote!(#a * #b),
                    BinOp::Div => quote!(#a / #b),
                }
            }
            Rhs::Call(f, a) => {
                let a = self.operand(a);
                let f = self.func(*f);
                quote!(estimator_core::math::#f(#a))
            }
            Rhs::Select(c, a, b) => {
                let (c, a, b) = (self.cond(c), self.operand(a), self.operand(b));
                quote!(if #c { #a } else { #b })
            }
        }
    }

    fn func(&self, f: Func) -> Ident {
        let f64_name = match f {
            Func::Sqrt => "sqrt",
            Func::Sin => "sin",
            Func::Cos => "cos",
            Func::Tan => "tan",
            Func::Exp => "exp",
            Func::Ln => "log",
        };
        match self.precision {
            Precision::F64 => format_ident!("{}", f64_name),
            Precision::F32 => format_ident!("{}f", f64_name),
        }
    }

    fn cond(&mut self, c: &Cond) -> TokenStream {
        match c {
            Cond::NotFinite(o) => {
                let o = self.operand_in(o, ATOM);
                quote!(!#o.is_finite())
            }
            Cond::NotPositiveFinite(o) => {
                let o = self.operand_in(o, ATOM);
                quote!(!(#o > 0.0 && #o.is_finite()))
            }
            Cond::PositiveFinite(o) => {
                let o = self.operand_in(o, ATOM);
                quote!(#o > 0.0 && #o.is_finite())
            }
            Cond::Greater(a, b) => {
                let (a, b) = (self.operand_in(a, SUM), self.operand_in(b, SUM));
                quote!(#a > #b)
            }
            Cond::RowDisabled(row) => {
                let v = super::module::row_variant(&self.lf.rows[*row].name);
                quote!(!self.rows.contains(Row::#v))
            }
            Cond::Inhibiting => quote!(!self.inhibit.is_empty()),
        }
    }

    fn exit(&mut self, exit: &Exit, values: &[Operand], tail: bool) -> TokenStream {
        let result = match exit {
            Exit::Accept { nu, s } => {
                let (nu, s) = (self.operand(nu), self.operand(s));
                quote!(Ok(Innovation { nu: #nu, s: #s }))
            }
            Exit::Reject(r) => {
                let r = reject_ident(*r);
                quote!(Err(Reject::#r))
            }
        };
        match *self.exit_to.last().unwrap_or(&ExitTo::Return) {
            ExitTo::Return if tail => result,
            ExitTo::Return => quote!(return #result;),
            ExitTo::RowScope(slot) => {
                let value = self.scope_value(result, values, slot);
                if tail {
                    value
                } else {
                    let label = row_label(slot);
                    quote!(break #label #value;)
                }
            }
        }
    }

    /// `(result, [u…], [k…])` for the row scope `slot` (its output groups).
    fn scope_value(&mut self, result: TokenStream, values: &[Operand], slot: usize) -> TokenStream {
        let groups = self.scope_groups(slot);
        let mut parts = vec![result];
        let mut rest = values;
        for len in groups {
            let (group, tail) = rest.split_at(len.min(rest.len()));
            rest = tail;
            if group.iter().all(|o| *o == Operand::Const(0.0)) {
                let n = Literal::usize_unsuffixed(len);
                parts.push(quote!([0.0; #n]));
            } else {
                let items: Vec<TokenStream> = group.iter().map(|o| self.operand(o)).collect();
                parts.push(quote!([#(#items),*]));
            }
        }
        quote!((#(#parts),*))
    }

    fn scope_groups(&self, slot: usize) -> Vec<usize> {
        fn find(list: &[Stmt], slot: usize) -> Option<Vec<usize>> {
            list.iter().find_map(|s| match s {
                Stmt::RowScope {
                    slot: k, groups, ..
                } if *k == slot => Some(groups.clone()),
                other => nested(other).into_iter().find_map(|l| find(l, slot)),
            })
        }
        find(&self.f.body, slot).unwrap_or_default()
    }

    fn row_scope(
        &mut self,
        slot: usize,
        outputs: &[Local],
        groups: &[usize],
        body: &[Stmt],
    ) -> TokenStream {
        self.exit_to.push(ExitTo::RowScope(slot));
        let inner = self.list(body, true);
        self.exit_to.pop();
        let result = format_ident!("result{}", slot);
        let mut patterns = vec![quote!(#result)];
        let mut types = vec![quote!(Result<Innovation, Reject>)];
        let mut rest = outputs;
        for &len in groups {
            let (group, tail) = rest.split_at(len.min(rest.len()));
            rest = tail;
            let names = group.iter().map(|l| &self.names[l.index()]);
            patterns.push(quote!([#(#names),*]));
            let n = Literal::usize_unsuffixed(len);
            types.push(quote!([Scalar; #n]));
        }
        let label = row_label(slot);
        let index = Literal::usize_unsuffixed(slot);
        quote! {
            let (#(#patterns),*): (#(#types),*) = #label: { #inner };
            results[#index] = #result;
        }
    }

    fn call_row(&mut self, slot: usize, row: usize) -> TokenStream {
        let r = &self.lf.rows[row];
        let f = format_ident!("update_{}", r.name);
        let v = super::module::row_variant(&r.name);
        let index = Literal::usize_unsuffixed(slot);
        let y = self.measured(slot);
        let call = if self.lf.row_reads_inputs(r) {
            quote!(self.#f(#y, inputs))
        } else {
            quote!(self.#f(#y))
        };
        quote! {
            results[#index] = if self.rows.contains(Row::#v) { #call } else { Err(Reject::Disabled) };
        }
    }

    fn place(&self, p: &Place) -> TokenStream {
        let spec = &self.lf.spec;
        let lit = |k: usize| Literal::usize_unsuffixed(k);
        match *p {
            Place::State(i) => {
                let i = lit(i);
                quote!(self.state.x[#i])
            }
            Place::Cov(k) => {
                let k = lit(k);
                quote!(self.cov.p[#k])
            }
            Place::Param(ParamRef::Model { param, element }) => {
                let p = &spec.params[param];
                let field = format_ident!("{}", p.name);
                if p.ty == estimator_spec::model::Type::Scalar {
                    quote!(self.params.#field)
                } else {
                    let e = lit(element);
                    quote!(self.params.#field[#e])
                }
            }
            Place::Param(ParamRef::Noise { state }) => {
                let block = spec
                    .states
                    .iter()
                    .find(|b| state >= b.offset && state < b.offset + b.len());
                let (name, k) = block.map_or(("", 0), |b| (b.name.as_str(), state - b.offset));
                let field = format_ident!("q_{}", name);
                let k = lit(k);
                quote!(self.params.#field[#k])
            }
            Place::Param(ParamRef::Variance { measurement, row }) => {
                let field = format_ident!("r_{}", spec.measurements[measurement].name);
                let row = lit(row);
                quote!(self.params.#field[#row])
            }
            Place::Param(ParamRef::Gate { measurement }) => {
                let field = format_ident!("gate_{}", spec.measurements[measurement].name);
                quote!(self.params.#field)
            }
            Place::Input(k) => self.input(k),
            Place::Measured(k) => self.measured(k),
            Place::Dt => quote!(dt),
        }
    }

    fn input(&self, k: usize) -> TokenStream {
        let spec = &self.lf.spec;
        let offsets = spec.input_offsets();
        for (u, &off) in spec.inputs.iter().zip(&offsets) {
            if k >= off && k < off + u.ty.len() {
                let field = format_ident!("{}", u.name);
                if u.ty == estimator_spec::model::Type::Scalar {
                    return quote!(inputs.#field);
                }
                let e = Literal::usize_unsuffixed(k - off);
                return quote!(inputs.#field[#e]);
            }
        }
        quote!(0.0)
    }

    /// An operand where any expression fits (a statement's right-hand side, an argument).
    fn operand(&self, o: &Operand) -> TokenStream {
        self.operand_in(o, 0)
    }

    /// An operand where only expressions of precedence `min` or more fit unparenthesised.
    fn operand_in(&self, o: &Operand, min: u8) -> TokenStream {
        match o {
            Operand::Local(l) => match self.inline.get(l) {
                Some((expr, p)) if *p >= min => expr.clone(),
                Some((expr, _)) => quote!((#expr)),
                None => {
                    let name = &self.names[l.index()];
                    quote!(#name)
                }
            },
            Operand::Const(v) => {
                let lit = scalar_literal(*v, self.precision);
                if *v < 0.0 && min > 0 {
                    quote!((#lit))
                } else {
                    lit
                }
            }
        }
    }
}

/// One identifier per local, unique in the function: no `let` shadows another, so a name
/// always means the one local it was given to (`P3_7` reloaded after a store is `P3_7_2`).
fn unique_names(bases: Vec<String>) -> Vec<Ident> {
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
        out.push(Ident::new(&name, Span::call_site()));
    }
    out
}

/// A constant of the target precision: its value rounded to it, written in the shortest
/// form that parses back to that value (so the interpreter's `Scalar::from_f64` agrees).
pub(super) fn scalar_literal(v: f64, precision: Precision) -> TokenStream {
    if v.is_nan() {
        quote!(Scalar::NAN)
    } else if v == f64::INFINITY {
        quote!(Scalar::INFINITY)
    } else if v == f64::NEG_INFINITY {
        quote!(Scalar::NEG_INFINITY)
    } else {
        let lit = match precision {
            Precision::F64 => Literal::f64_unsuffixed(v),
            Precision::F32 => {
                let r = v as f32;
                if r.is_infinite() {
                    return if r > 0.0 {
                        quote!(Scalar::INFINITY)
                    } else {
                        quote!(Scalar::NEG_INFINITY)
                    };
                }
                Literal::f32_unsuffixed(r)
            }
        };
        quote!(#lit)
    }
}

fn row_label(slot: usize) -> TokenStream {
    let label = syn::Lifetime::new(&format!("'row{slot}"), Span::call_site());
    quote!(#label)
}

pub(super) fn reject_ident(r: Reject) -> Ident {
    let name = match r {
        Reject::NonFiniteMeasurement => "NonFiniteMeasurement",
        Reject::NonPositiveVariance => "NonPositiveVariance",
        Reject::Gate => "Gate",
        Reject::Disabled => "Disabled",
    };
    format_ident!("{}", name)
}

fn stmt_operands(stmt: &Stmt) -> Vec<Operand> {
    stmt.operands()
}

fn nested(stmt: &Stmt) -> Vec<&[Stmt]> {
    stmt.nested()
}

/// The locals a list binds for the statements after it.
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
