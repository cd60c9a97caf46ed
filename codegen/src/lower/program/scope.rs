//! [`FnBuilder`]: builds one IR function — locals, nested statement lists, which local
//! holds each symbol's current value — and translates a lowered [`Step`] into statements.
//!
//! Symbols of the model are read where first needed ([`FnBuilder::symbol`] loads them
//! into the current scope); a binding made inside a scope ends with it, as a `let` would.

use std::collections::{BTreeSet, HashMap};

use crate::ir::{BinOp, Cond, Cost, Exit, Function, FunctionKind, Local, LocalName, Operand};
use crate::ir::{ParamRef, Place, Rhs, Stmt};
use crate::lower::{LoweredFilter, Step, Target};
use crate::sym::{self, ExprId, Instr, Node, SymbolId};

/// Where each module-wide symbol of a lowered filter lives.
pub(super) struct Places {
    of: HashMap<SymbolId, Place>,
}

impl Places {
    pub(super) fn new(lf: &LoweredFilter) -> Self {
        let graph = &lf.model.graph;
        let mut of = HashMap::new();
        let mut put = |e: ExprId, place: Place| {
            if let Some(s) = graph.symbol_id(e) {
                of.insert(s, place);
            }
        };
        for (i, &e) in lf.model.symbols.states.iter().enumerate() {
            put(e, Place::State(i));
        }
        for (k, &e) in lf.cov_symbols.iter().enumerate() {
            put(e, Place::Cov(k));
        }
        let offsets = lf.spec.param_offsets();
        for (param, (p, &off)) in lf.spec.params.iter().zip(&offsets).enumerate() {
            if lf.is_fixed(param) {
                continue;
            }
            for element in 0..p.ty.len() {
                put(
                    lf.model.symbols.params[off + element],
                    Place::Param(ParamRef::Model { param, element }),
                );
            }
        }
        for (k, &e) in lf.model.symbols.inputs.iter().enumerate() {
            put(e, Place::Input(k));
        }
        put(lf.model.symbols.dt, Place::Dt);
        for (state, e) in lf.noise_params.iter().enumerate() {
            if let Some(e) = *e {
                put(e, Place::Param(ParamRef::Noise { state }));
            }
        }
        for (measurement, rows) in lf.variance_params.iter().enumerate() {
            for (row, &e) in rows.iter().enumerate() {
                put(e, Place::Param(ParamRef::Variance { measurement, row }));
            }
        }
        Places { of }
    }

    pub(super) fn get(&self, s: SymbolId) -> Option<Place> {
        self.of.get(&s).copied()
    }
}

/// One function under construction.
pub(super) struct FnBuilder<'a> {
    pub(super) lf: &'a LoweredFilter,
    places: &'a Places,
    locals: Vec<LocalName>,
    /// The statement lists being filled, innermost last.
    lists: Vec<Vec<Stmt>>,
    /// The symbol bindings of each open scope, innermost last.
    bindings: Vec<HashMap<SymbolId, Operand>>,
    reads_inputs: bool,
    steps: u32,
}

impl<'a> FnBuilder<'a> {
    pub(super) fn new(lf: &'a LoweredFilter, places: &'a Places) -> Self {
        FnBuilder {
            lf,
            places,
            locals: Vec::new(),
            lists: vec![Vec::new()],
            bindings: vec![HashMap::new()],
            reads_inputs: false,
            steps: 0,
        }
    }

    pub(super) fn finish(mut self, name: String, kind: FunctionKind, doc: String) -> Function {
        let body = self.lists.pop().unwrap_or_default();
        Function {
            name,
            kind,
            doc,
            reads_inputs: self.reads_inputs,
            locals: self.locals,
            body,
        }
    }

    pub(super) fn push(&mut self, stmt: Stmt) {
        if let Some(list) = self.lists.last_mut() {
            list.push(stmt);
        }
    }

    /// A fresh local (for outputs bound by a later statement).
    pub(super) fn fresh(&mut self, name: LocalName) -> Local {
        self.locals.push(name);
        Local(self.locals.len() as u32 - 1)
    }

    /// `name = rhs`, counted towards `cost`.
    pub(super) fn let_(&mut self, name: LocalName, rhs: Rhs, cost: Cost) -> Operand {
        if let Rhs::Load(Place::Input(_)) = rhs {
            self.reads_inputs = true;
        }
        let dst = self.fresh(name);
        self.push(Stmt::Let { dst, rhs, cost });
        Operand::Local(dst)
    }

    pub(super) fn binary(
        &mut self,
        name: LocalName,
        op: BinOp,
        a: Operand,
        b: Operand,
        cost: Cost,
    ) -> Operand {
        self.let_(name, Rhs::Binary(op, a, b), cost)
    }

    /// Opens a scope: statements and bindings go to it until [`Self::close`].
    pub(super) fn open(&mut self) {
        self.lists.push(Vec::new());
        self.bindings.push(HashMap::new());
    }

    /// Closes the innermost scope and returns its statements.
    pub(super) fn close(&mut self) -> Vec<Stmt> {
        self.bindings.pop();
        self.lists.pop().unwrap_or_default()
    }

    /// `if cond { exit with values }`.
    pub(super) fn guard(&mut self, cond: Cond, exit: Exit, values: Vec<Operand>) {
        self.push(Stmt::If {
            cond,
            then: vec![Stmt::Exit { exit, values }],
            otherwise: Vec::new(),
        });
    }

    pub(super) fn bind(&mut self, s: SymbolId, value: Operand) {
        if let Some(scope) = self.bindings.last_mut() {
            scope.insert(s, value);
        }
    }

    /// The current value of symbol `s`: its binding, or a load of its place into the
    /// current scope.
    pub(super) fn symbol(&mut self, s: SymbolId) -> Operand {
        if let Some(v) = self.bindings.iter().rev().find_map(|b| b.get(&s)) {
            return *v;
        }
        let place = self.places.get(s).unwrap_or(Place::Dt);
        debug_assert!(self.places.get(s).is_some(), "unbound symbol");
        let v = self.let_(LocalName::Symbol(s), Rhs::Load(place), Cost::Core);
        self.bind(s, v);
        v
    }

    /// State element `i`'s current value.
    pub(super) fn state(&mut self, i: usize) -> Operand {
        let e = self.lf.model.symbols.states[i];
        self.expr(e)
    }

    /// A constant or a symbol of the graph as an operand.
    pub(super) fn expr(&mut self, e: ExprId) -> Operand {
        match self.lf.model.graph.node(e) {
            Node::Const(v) => Operand::Const(v.get()),
            _ => match self.lf.model.graph.symbol_id(e) {
                Some(s) => self.symbol(s),
                None => Operand::Const(f64::NAN),
            },
        }
    }

    /// Loads every symbol of `used` that has a place, in symbol order.
    pub(super) fn preload(&mut self, used: &BTreeSet<SymbolId>) {
        for &s in used {
            if self.places.get(s).is_some() {
                self.symbol(s);
            }
        }
    }

    /// The statements of one lowered step; new state values go to `new_state`.
    pub(super) fn step(&mut self, step: &Step, new_state: &mut [Option<Operand>]) {
        // A step whose every output is stored gets a scope of its own.
        let own_scope =
            !step.targets.is_empty() && step.targets.iter().all(|t| matches!(t, Target::Cov(_)));
        if own_scope {
            self.open();
        }
        if step.load_cov {
            self.reload_covariance(step);
        }
        let number = self.steps;
        self.steps += 1;
        let program = &step.program;
        let (names, store_after) = self.temp_names(step, number);
        let mut temps: Vec<Operand> = Vec::with_capacity(program.temps.len());
        for (t, instr) in program.temps.iter().enumerate() {
            let rhs = self.instr(instr, &temps);
            let v = self.let_(names[t].clone(), rhs, Cost::Core);
            temps.push(v);
            if let Some(slot) = store_after[t] {
                self.push(Stmt::Store {
                    place: Place::Cov(slot),
                    value: v,
                });
            }
        }
        for (k, (target, out)) in step.targets.iter().zip(&program.outputs).enumerate() {
            let value = self.operand(out, &temps);
            // The first target of a temp that is a covariance slot is stored with it.
            let stored_with_temp = matches!(out, sym::Operand::Temp(t)
                if first_target_of(step, *t as usize) == Some(k));
            match *target {
                Target::Local(s) => self.bind(s, value),
                Target::State(i) => new_state[i] = Some(value),
                Target::Cov(slot) if !stored_with_temp => self.push(Stmt::Store {
                    place: Place::Cov(slot),
                    value,
                }),
                Target::Cov(_) => {}
            }
        }
        if own_scope {
            let body = self.close();
            self.push(Stmt::Block(body));
        }
    }

    /// The covariance entries a `load_cov` step reads, as they are now.
    fn reload_covariance(&mut self, step: &Step) {
        for s in used_symbols([step]) {
            if let Some(Place::Cov(slot)) = self.places.get(s) {
                let v = self.let_(
                    LocalName::Symbol(s),
                    Rhs::Load(Place::Cov(slot)),
                    Cost::Core,
                );
                self.bind(s, v);
            }
        }
    }

    /// Each temp's name (the first target it is the output of, or `t<step>_<k>`), and the
    /// covariance slot stored right after it is computed.
    fn temp_names(&self, step: &Step, number: u32) -> (Vec<LocalName>, Vec<Option<usize>>) {
        let n = step.program.temps.len();
        let mut names: Vec<LocalName> = (0..n)
            .map(|k| LocalName::Temp {
                step: number,
                k: k as u32,
            })
            .collect();
        let mut store_after = vec![None; n];
        for t in 0..n {
            let Some(k) = first_target_of(step, t) else {
                continue;
            };
            names[t] = match step.targets[k] {
                Target::Local(s) => LocalName::Symbol(s),
                Target::State(i) => LocalName::NewState(i),
                Target::Cov(slot) => {
                    store_after[t] = Some(slot);
                    LocalName::NewCov(slot)
                }
            };
        }
        (names, store_after)
    }

    fn operand(&mut self, o: &sym::Operand, temps: &[Operand]) -> Operand {
        match *o {
            sym::Operand::Temp(t) => temps
                .get(t as usize)
                .copied()
                .unwrap_or(Operand::Const(f64::NAN)),
            sym::Operand::Symbol(s) => self.symbol(s),
            sym::Operand::Const(v) => Operand::Const(v),
        }
    }

    fn instr(&mut self, instr: &Instr, temps: &[Operand]) -> Rhs {
        let mut op = |o: &sym::Operand| self.operand(o, temps);
        match instr {
            Instr::Add(a, b) => Rhs::Binary(BinOp::Add, op(a), op(b)),
            Instr::Sub(a, b) => Rhs::Binary(BinOp::Sub, op(a), op(b)),
            Instr::Mul(a, b) => Rhs::Binary(BinOp::Mul, op(a), op(b)),
            Instr::Div(a, b) => Rhs::Binary(BinOp::Div, op(a), op(b)),
            Instr::Neg(a) => Rhs::Neg(op(a)),
            Instr::Call(f, a) => Rhs::Call(*f, op(a)),
        }
    }
}

/// The first target whose output is temp `t`.
fn first_target_of(step: &Step, t: usize) -> Option<usize> {
    step.program
        .outputs
        .iter()
        .position(|o| matches!(o, sym::Operand::Temp(x) if *x as usize == t))
}

/// The symbols the steps read.
pub(crate) fn used_symbols<'s>(steps: impl IntoIterator<Item = &'s Step>) -> BTreeSet<SymbolId> {
    let mut used = BTreeSet::new();
    for step in steps {
        let operands = step
            .program
            .temps
            .iter()
            .flat_map(Instr::operands)
            .chain(step.program.outputs.iter().copied());
        for o in operands {
            if let sym::Operand::Symbol(s) = o {
                used.insert(s);
            }
        }
    }
    used
}
