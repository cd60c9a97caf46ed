//! The filter IR: every statement of every function a filter module has, target-neutral.
//!
//! A [`FilterIr`] is built by [`crate::lower::program`] from a lowered filter and read by
//! three consumers that add nothing to it: the printers ([`crate::emit`]), the op-count
//! pass ([`ops`]) and the interpreter ([`crate::interp`]). Because the printed code and
//! the interpreter perform the same operations in the same order, they give the same bits.
//!
//! The IR is structured (no jumps) and in SSA form: every [`Local`] is assigned once, by a
//! [`Stmt::Let`] of one operation, and is visible from there to the end of the statement
//! list it was defined in (nested lists included). Memory is the filter's state, packed
//! covariance and parameters, read by [`Rhs::Load`] and written by [`Stmt::Store`] and
//! [`Stmt::Update`]; the inputs, the period and the measured values are read-only.

pub mod ops;

use crate::sym::Func;
pub use estimator_core::Reject;

/// A scalar local of one function.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Local(pub u32);

impl Local {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// What a local is called in printed code. Printers turn these into identifiers of
/// their language; names are unique among the locals live at the same point.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum LocalName {
    /// Named after a symbol of the model or of the lowering (`q_0`, `P3_7`, `u5`, `H2`).
    Symbol(crate::sym::SymbolId),
    /// Temporary `k` of step `step` of the function (`t3_12`).
    Temp { step: u32, k: u32 },
    /// The new value of state element `i` (`q_0_new`).
    NewState(usize),
    /// State element `i` after renormalisation (`q_0_unit`).
    Unit(usize),
    /// The new value of packed covariance slot `k` (`P3_7_new`).
    NewCov(usize),
    /// A fixed name and two indices (`gain_u`, 1, 4 → `gain_u1_4`).
    Indexed2(&'static str, usize, usize),
    /// A fixed name and an index (`k`, 3 → `k3`; `c`, 0 → `c0`).
    Indexed(&'static str, usize),
    /// A fixed name (`nu`, `inv_s`, `nu_over_s`, `gate`).
    Fixed(&'static str),
}

/// An operand: a local or a constant (stored in `f64`, rounded to the target precision
/// once, as [`estimator_core::Scalar::from_f64`] does).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Operand {
    Local(Local),
    Const(f64),
}

/// A runtime parameter element.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ParamRef {
    /// Element `element` (row-major) of spec parameter `param`.
    Model { param: usize, element: usize },
    /// The process noise of state element `state`.
    Noise { state: usize },
    /// The noise variance of row `row` of measurement `measurement`.
    Variance { measurement: usize, row: usize },
    /// The innovation gate of measurement `measurement`.
    Gate { measurement: usize },
    /// The plausibility bound of measurement `measurement`.
    Bound { measurement: usize },
    /// The variance floor of state element `state` (`floor = …;`).
    Floor { state: usize },
    /// The variance ceiling of state element `state` (`ceiling = …;`).
    Ceiling { state: usize },
    /// The maximum prediction interval (`prediction_limit = …;`).
    PredictionLimit,
}

/// A memory place or a read-only argument.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Place {
    /// State element `i` (read-write).
    State(usize),
    /// Packed covariance slot `k` (read-write).
    Cov(usize),
    /// A runtime parameter (read-only in the filter's functions).
    Param(ParamRef),
    /// Flat input element `k`.
    Input(usize),
    /// The measured value of row `k` of the call (0 for a scalar row function).
    Measured(usize),
    /// The prediction period.
    Dt,
    /// Seconds predicted since the last accepted row (read-write; a filter with a
    /// prediction limit only).
    Since,
    /// How many times the prediction limit reset the uncertain states (read-write, counted
    /// in the filter's scalar type; a filter with a prediction limit only).
    Resets,
}

/// A binary operation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
}

/// A condition.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cond {
    /// The operand is NaN or infinite.
    NotFinite(Operand),
    /// The operand is not (greater than zero and finite).
    NotPositiveFinite(Operand),
    /// The operand is greater than zero and finite.
    PositiveFinite(Operand),
    /// `a > b`.
    Greater(Operand, Operand),
    /// `y` is not within `[-b, b]` (`!(y <= b && y >= -b)`).
    Outside(Operand, Operand),
    /// `a` is not within `[0, b]` (`!(a >= 0 && a <= b)`: true for NaN).
    NotWithin(Operand, Operand),
    /// Row `row` is switched off in the filter's row mask.
    RowDisabled(usize),
    /// Some state is inhibited.
    Inhibiting,
    /// State `i` is inhibited (an error-state quaternion's correction, which the shared
    /// loop does not apply).
    Inhibited(usize),
}

/// The right-hand side of a [`Stmt::Let`]: at most one arithmetic operation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rhs {
    /// The operand as it is.
    Copy(Operand),
    /// The current value of a place.
    Load(Place),
    Neg(Operand),
    Binary(BinOp, Operand, Operand),
    Call(Func, Operand),
    /// `if cond { a } else { b }` (no operation).
    Select(Cond, Operand, Operand),
}

/// What an operation counts towards in the op tables.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Cost {
    /// The filter arithmetic proper.
    Core,
    /// Quaternion renormalisation.
    Renormalize,
    /// Rejection checks (the gate's products) and covariance safeguards.
    Check,
}

/// How a row's function ends, or one row of a vector update does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Exit {
    /// Fused: the innovation and its variance.
    Accept { nu: Operand, s: Operand },
    /// Not fused, state and covariance untouched.
    Reject(Reject),
}

/// One statement.
#[derive(Clone, Debug, PartialEq)]
pub enum Stmt {
    /// `dst = rhs`, one operation counted towards `cost`.
    Let { dst: Local, rhs: Rhs, cost: Cost },
    /// `place = value` (a state element or a covariance slot).
    Store { place: Place, value: Operand },
    /// `place = place op value`, one operation counted as [`Cost::Core`].
    Update {
        place: Place,
        op: BinOp,
        value: Operand,
    },
    /// A nested scope: its locals are not visible after it.
    Block(Vec<Stmt>),
    /// A two-way branch (each branch a scope).
    If {
        cond: Cond,
        then: Vec<Stmt>,
        otherwise: Vec<Stmt>,
    },
    /// Leaves the row: returns from a row function, or ends the enclosing
    /// [`Stmt::RowScope`], binding its outputs to `values` (in order).
    Exit { exit: Exit, values: Vec<Operand> },
    /// One row of a vector update, in a scope of its own, whose [`Stmt::Exit`] sets result
    /// `slot` of the vector update and binds `outputs` (visible after the scope). Its
    /// outputs are grouped for printing (`[u0, u1]`, `[k0, k1]`: `groups` lengths).
    RowScope {
        slot: usize,
        row: usize,
        outputs: Vec<Local>,
        groups: Vec<usize>,
        body: Vec<Stmt>,
    },
    /// Result `slot` of a vector update is row `row`'s function applied to the call's
    /// measured value `slot` (or [`Reject::Disabled`] when the row is switched off).
    CallRow { slot: usize, row: usize },
    /// The shared correction ([`estimator_core::correct::correct_masked`]) with `u`, one
    /// operand per state: the state (except inhibited elements), the covariance (except
    /// the inhibited × inhibited block), then every quaternion block renormalised.
    MaskedCorrection {
        u: Vec<Operand>,
        nu_over_s: Operand,
        inv_s: Operand,
    },
}

impl Stmt {
    /// The operands this statement reads itself (not those of its nested lists).
    pub fn operands(&self) -> Vec<Operand> {
        let cond = |c: &Cond| match *c {
            Cond::NotFinite(a) | Cond::NotPositiveFinite(a) | Cond::PositiveFinite(a) => vec![a],
            Cond::Greater(a, b) | Cond::Outside(a, b) | Cond::NotWithin(a, b) => vec![a, b],
            Cond::RowDisabled(_) | Cond::Inhibiting | Cond::Inhibited(_) => Vec::new(),
        };
        match self {
            Stmt::Let { rhs, .. } => match *rhs {
                Rhs::Copy(a) | Rhs::Neg(a) | Rhs::Call(_, a) => vec![a],
                Rhs::Load(_) => Vec::new(),
                Rhs::Binary(_, a, b) => vec![a, b],
                Rhs::Select(c, a, b) => {
                    let mut v = cond(&c);
                    v.extend([a, b]);
                    v
                }
            },
            Stmt::Store { value, .. } | Stmt::Update { value, .. } => vec![*value],
            Stmt::If { cond: c, .. } => cond(c),
            Stmt::Exit { exit, values } => {
                let mut v = values.clone();
                if let Exit::Accept { nu, s } = exit {
                    v.extend([*nu, *s]);
                }
                v
            }
            Stmt::MaskedCorrection {
                u,
                nu_over_s,
                inv_s,
            } => {
                let mut v = u.clone();
                v.extend([*nu_over_s, *inv_s]);
                v
            }
            Stmt::Block(_) | Stmt::RowScope { .. } | Stmt::CallRow { .. } => Vec::new(),
        }
    }

    /// The statement lists nested in this statement.
    pub fn nested(&self) -> Vec<&[Stmt]> {
        match self {
            Stmt::Block(b) | Stmt::RowScope { body: b, .. } => vec![b.as_slice()],
            Stmt::If {
                then, otherwise, ..
            } => vec![then.as_slice(), otherwise.as_slice()],
            _ => Vec::new(),
        }
    }
}

/// What a function is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FunctionKind {
    /// `predict(dt, inputs)`.
    Predict,
    /// The update of one scalar row (global row index): `Result<Innovation, Reject>`.
    Row(usize),
    /// The vector update of one measurement: one result per row.
    Vector { measurement: usize, fused: bool },
}

/// One function of the filter.
#[derive(Clone, Debug, PartialEq)]
pub struct Function {
    /// `predict`, `update_gyro_x`, `update_gyro`.
    pub name: String,
    pub kind: FunctionKind,
    /// What the function does, one paragraph (printed as its doc comment).
    pub doc: String,
    /// Whether the body reads inputs (the function then takes them).
    pub reads_inputs: bool,
    /// The name of every local, indexed by [`Local`].
    pub locals: Vec<LocalName>,
    pub body: Vec<Stmt>,
}

/// One measurement in the dispatch tables.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MeasurementEntry {
    pub name: String,
    /// Its first row (global index) and number of rows.
    pub first_row: usize,
    pub rows: usize,
    /// Its vector update (an index into [`FilterIr::vectors`]), for two rows or more.
    pub vector: Option<usize>,
}

/// Every function of a filter, and the tables that dispatch to them.
#[derive(Clone, Debug, PartialEq)]
pub struct FilterIr {
    pub predict: Function,
    /// One function per scalar row, in row order.
    pub rows: Vec<Function>,
    /// The vector updates, in measurement order.
    pub vectors: Vec<Function>,
    pub measurements: Vec<MeasurementEntry>,
    /// Quaternion blocks `(offset, len)` renormalised by the shared correction.
    pub renormalize: Vec<(usize, usize)>,
    /// The number of stored covariance entries.
    pub stored: usize,
    /// When every stored row of P is a contiguous run of columns from the diagonal: the
    /// end (exclusive) of each row's run, for the shared correction's fast walk.
    pub row_end: Option<Vec<usize>>,
}

impl FilterIr {
    /// Every constant operand of every function, with the function's name.
    pub fn constants(&self) -> Vec<(&str, f64)> {
        fn walk<'a>(name: &'a str, list: &[Stmt], out: &mut Vec<(&'a str, f64)>) {
            for stmt in list {
                for o in stmt.operands() {
                    if let Operand::Const(v) = o {
                        out.push((name, v));
                    }
                }
                for inner in stmt.nested() {
                    walk(name, inner, out);
                }
            }
        }
        let mut out = Vec::new();
        for f in self.functions() {
            walk(&f.name, &f.body, &mut out);
        }
        out
    }

    /// Every function, predict first, then the rows, then the vector updates.
    pub fn functions(&self) -> impl Iterator<Item = &Function> {
        std::iter::once(&self.predict)
            .chain(&self.rows)
            .chain(&self.vectors)
    }
}
