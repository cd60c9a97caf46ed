//! The checked estimator model: what a valid spec means, with every name resolved,
//! every expression typed and every constant evaluated.
//!
//! This is the contract between the spec language and everything downstream (the
//! symbolic layer in `codegen`, the numeric evaluator, the dense reference EKF). It holds
//! no syntax and no source text, only byte spans for diagnostics raised later and the
//! sha256 of the source it was checked from ([`SourceHash`], printed in generated files).

use std::fmt;

/// A byte range in the spec source, for diagnostics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Span {
    pub start: usize,
    pub end: usize,
}

/// The sha256 of a spec's source bytes as given to the parser (a file's bytes exactly,
/// byte-order mark and line endings included); all zeros for a model not parsed from
/// source. Generated files print its first 16 hex digits, so a file says which source it
/// came from.
#[derive(Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct SourceHash(pub [u8; 32]);

impl SourceHash {
    /// The sha256 of `source`.
    pub fn of(source: &[u8]) -> Self {
        use sha2::Digest as _;
        SourceHash(sha2::Sha256::digest(source).into())
    }

    /// All 64 lower-case hex digits.
    pub fn hex(&self) -> String {
        self.0.iter().map(|b| format!("{b:02x}")).collect()
    }

    /// The first 16 hex digits (64 bits), what generated files print.
    pub fn short(&self) -> String {
        self.hex()[..16].to_owned()
    }
}

impl fmt::Debug for SourceHash {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "SourceHash({})", self.hex())
    }
}

/// Floating-point precision of the generated code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Precision {
    F32,
    F64,
}

impl Precision {
    pub fn as_str(self) -> &'static str {
        match self {
            Precision::F32 => "f32",
            Precision::F64 => "f64",
        }
    }
}

/// The declared type of a state block, parameter, input or measurement.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Type {
    Scalar,
    /// A column vector of `n` elements (`vecN`).
    Vector(usize),
    /// A unit quaternion `[q0, q1, q2, q3]`, scalar first (a 4-vector that is renormalised).
    Quat,
    /// A `rows x cols` matrix, flattened row-major where it is stored as states.
    Matrix(usize, usize),
}

impl Type {
    /// Number of scalar elements.
    pub fn len(self) -> usize {
        self.shape().len()
    }

    /// Whether the type has no elements (never, for a checked spec).
    pub fn is_empty(self) -> bool {
        self.len() == 0
    }

    /// The shape that expressions of this type have.
    pub fn shape(self) -> Shape {
        match self {
            Type::Scalar => Shape::Scalar,
            Type::Vector(n) => Shape::Vector(n),
            Type::Quat => Shape::Vector(4),
            Type::Matrix(r, c) => Shape::Matrix(r, c),
        }
    }
}

impl fmt::Display for Type {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Type::Scalar => write!(f, "scalar"),
            Type::Vector(n) => write!(f, "vec{n}"),
            Type::Quat => write!(f, "quat"),
            Type::Matrix(r, c) => write!(f, "mat{r}x{c}"),
        }
    }
}

/// The shape of a typed expression.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Shape {
    Scalar,
    Vector(usize),
    Matrix(usize, usize),
}

impl Shape {
    /// Number of scalar elements.
    pub fn len(self) -> usize {
        match self {
            Shape::Scalar => 1,
            Shape::Vector(n) => n,
            Shape::Matrix(r, c) => r * c,
        }
    }

    pub fn is_empty(self) -> bool {
        self.len() == 0
    }
}

impl fmt::Display for Shape {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Shape::Scalar => write!(f, "scalar"),
            Shape::Vector(n) => write!(f, "vec{n}"),
            Shape::Matrix(r, c) => write!(f, "mat{r}x{c}"),
        }
    }
}

/// How a block's process noise is given.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum NoiseKind {
    /// Continuous noise density `Qc`; the discrete covariance is `Te * Qc`.
    Density,
    /// Discrete variance added at every prediction, whatever the period.
    Variance,
}

/// Process noise of one state block: one value per element (diagonal).
#[derive(Clone, Debug, PartialEq)]
pub struct ProcessNoise {
    pub kind: NoiseKind,
    /// One strictly positive value per element of the block, row-major.
    pub values: Vec<f64>,
}

/// One state block (`state q: quat { ... }`).
#[derive(Clone, Debug, PartialEq)]
pub struct StateBlock {
    pub name: String,
    /// The `///` doc comment lines, joined with '\n' (empty when none).
    pub doc: String,
    pub ty: Type,
    /// Index of the block's first element in the state vector.
    pub offset: usize,
    /// Initial value per element (default: zeros, `[1,0,0,0]` for a quaternion).
    pub init: Vec<f64>,
    /// Initial variance per element (diagonal of P0, default 1).
    pub init_var: Vec<f64>,
    /// Process noise; `None` means the block has none (a constant, unless its equation moves it).
    pub noise: Option<ProcessNoise>,
    /// Renormalise after every predict and update (quaternions: default true).
    pub renormalize: bool,
    /// Error-state (multiplicative) attitude, `error_state = true;` (quaternions only): the
    /// covariance holds the rotation error `δθ` (3 components, at the indices of the
    /// quaternion's vector part `q_1..q_3`; the index of `q_0` has no covariance), and a
    /// correction applies `q ← q ⊗ (1, δθ/2)` (renormalised) and resets P.
    pub error_state: bool,
    /// Variance floor per element (`floor = …;`, ≥ 0): after every predict, a variance below
    /// it is raised to it (`P ← P + D`, D diagonal ≥ 0). `None`: no floor. An error-state
    /// quaternion's entry at `q_0` (no covariance) is unused.
    pub floor: Option<Vec<f64>>,
    /// Variance ceiling per element (`ceiling = …;`, > 0, ≥ the floor): after every
    /// predict, a finite variance above it has its row and column scaled by
    /// `√(ceiling / P_ii)` (`P ← D P D`), so it equals the ceiling. `None`: no ceiling.
    pub ceiling: Option<Vec<f64>>,
    pub span: Span,
}

impl StateBlock {
    pub fn len(&self) -> usize {
        self.ty.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Name of element `i` (0-based, row-major), e.g. `q_0`, `b_g_2`; a scalar block is its name.
    pub fn element_name(&self, i: usize) -> String {
        if self.ty == Type::Scalar {
            self.name.clone()
        } else {
            format!("{}_{}", self.name, i)
        }
    }

    /// The state indices without a covariance row: the scalar part `q_0` of an
    /// error-state quaternion, none otherwise.
    pub fn uncovaried(&self) -> Option<usize> {
        self.error_state.then_some(self.offset)
    }
}

/// A runtime constant with a default (`param g0: scalar = 9.81;`).
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    pub name: String,
    pub doc: String,
    pub ty: Type,
    /// Default value, row-major, `ty.len()` elements.
    pub default: Vec<f64>,
    pub span: Span,
}

/// A per-call value (`input acc: vec3;`).
#[derive(Clone, Debug, PartialEq)]
pub struct Input {
    pub name: String,
    pub doc: String,
    pub ty: Type,
    pub span: Span,
}

/// The sample period: a runtime argument of `predict`.
#[derive(Clone, Debug, PartialEq)]
pub struct Period {
    pub name: String,
    /// Nominal value in seconds (used by run loops and as a documented default).
    pub default: f64,
}

/// Binary operators of typed expressions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BinOp {
    /// Element-wise addition of equal shapes.
    Add,
    /// Element-wise subtraction of equal shapes.
    Sub,
    /// Scalar·anything, anything·scalar, matrix·vector, matrix·matrix.
    Mul,
    /// Anything divided by a scalar.
    Div,
}

/// Built-in functions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Builtin {
    /// `dcm(q)`: the 3x3 matrix C(q) rotating NED vectors into body axes (MODEL.md).
    Dcm,
    /// `omega(w)`: the 4x4 matrix with `dq/dt = 1/2 omega(w) q` (MODEL.md).
    Omega,
    /// `skew(v)`: the 3x3 cross-product matrix, `skew(a) * b = cross(a, b)`.
    Skew,
    Dot,
    Cross,
    /// Euclidean norm of a vector.
    Norm,
    Transpose,
    Sqrt,
    Sin,
    Cos,
    Tan,
    Exp,
    Ln,
}

impl Builtin {
    pub fn name(self) -> &'static str {
        match self {
            Builtin::Dcm => "dcm",
            Builtin::Omega => "omega",
            Builtin::Skew => "skew",
            Builtin::Dot => "dot",
            Builtin::Cross => "cross",
            Builtin::Norm => "norm",
            Builtin::Transpose => "transpose",
            Builtin::Sqrt => "sqrt",
            Builtin::Sin => "sin",
            Builtin::Cos => "cos",
            Builtin::Tan => "tan",
            Builtin::Exp => "exp",
            Builtin::Ln => "ln",
        }
    }
}

/// A typed, name-resolved expression. Every node knows its shape.
#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub shape: Shape,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    /// A numeric constant (also `pi`).
    Num(f64),
    /// A whole state block, by index into [`Estimator::states`].
    State(usize),
    /// A whole parameter, by index into [`Estimator::params`].
    Param(usize),
    /// A whole input, by index into [`Estimator::inputs`].
    Input(usize),
    /// The sample period.
    Period,
    /// A `let` binding, by index into the enclosing block's `lets`.
    Local(usize),
    Neg(Box<Expr>),
    Binary(BinOp, Box<Expr>, Box<Expr>),
    /// Integer power of a scalar.
    Pow(Box<Expr>, i32),
    /// `v[i]` (vector element) or `m[i]` (matrix row, a vector).
    Index(Box<Expr>, usize),
    /// `m[i, j]` or `m[i][j]`: one matrix element.
    Index2(Box<Expr>, usize, usize),
    /// `[a, b, c]` (scalars: a vector) or `[[..], [..]]` (equal vectors: matrix rows).
    Literal(Vec<Expr>),
    Call(Builtin, Vec<Expr>),
}

/// `let name = value;` inside a process or measurement block.
#[derive(Clone, Debug, PartialEq)]
pub struct Let {
    pub name: String,
    pub value: Expr,
}

/// The next-value equation of one state block.
#[derive(Clone, Debug, PartialEq)]
pub struct Transition {
    /// Index into [`Estimator::states`].
    pub state: usize,
    /// The block's value after one period, same shape as the block.
    pub value: Expr,
}

/// The process model: `let`s (in order; each may use earlier ones) and one equation per listed block.
/// Blocks without an equation keep their value (a random walk if they have noise).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Process {
    pub lets: Vec<Let>,
    pub transitions: Vec<Transition>,
    /// The maximum prediction interval in seconds (`prediction_limit = …;`): once the
    /// filter has been predicted longer than this since its last accepted row, every
    /// state whose variance grew past its initial variance (or is not finite, or negative)
    /// is reset to it, its row and column zeroed. `None`: no limit.
    pub prediction_limit: Option<f64>,
}

/// A measurement: a vector- or scalar-valued function of the state, fused row by row.
#[derive(Clone, Debug, PartialEq)]
pub struct Measurement {
    pub name: String,
    pub doc: String,
    pub ty: Type,
    /// Row names, one per component (`x, y, z` for a vec3; `0, 1, ..` otherwise; empty
    /// string for a scalar measurement).
    pub rows: Vec<String>,
    pub lets: Vec<Let>,
    /// The predicted measurement h(x); its shape is `ty.shape()`.
    pub model: Expr,
    /// Noise variance per row (diagonal R), strictly positive.
    pub variance: Vec<f64>,
    /// Default innovation gate γ (reject when ν² > γ·s); `None`: no gate by default.
    pub gate: Option<f64>,
    /// Default absolute plausibility bound: a row whose measured value has `|y|` above it
    /// is rejected as out of range (`None`: no bound by default).
    pub bound: Option<f64>,
    /// How late a sample arrives after the time it measures, in seconds (`delay = …;`, 0 when
    /// not given): the run loop fuses it against the state of that time.
    pub delay: f64,
    /// `compass = p;`: the measurement is the yaw error a magnetometer sample measures,
    /// levelled with the current attitude, against the reference field `p`: see
    /// `estimator_core::compass`.
    pub compass: Option<Compass>,
    /// `health = true;`: each row's correction is rejected
    /// ([`Reject::NegativeVariance`](https://docs.rs/estimator-core)) when it would make a
    /// variance negative, `u_a²/s > P_aa` for some state `a`, leaving state and P untouched.
    pub health: bool,
    pub span: Span,
}

/// A `compass` measurement's names: the reference field (a `vec3` parameter) and the
/// `quat` input the run loop sets to the current attitude before each sample.
#[derive(Clone, Debug, PartialEq)]
pub struct Compass {
    pub reference: String,
    pub attitude: String,
}

/// A checked estimator spec.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimator {
    pub name: String,
    pub doc: String,
    pub precision: Precision,
    pub period: Period,
    pub states: Vec<StateBlock>,
    pub params: Vec<Param>,
    pub inputs: Vec<Input>,
    pub process: Process,
    pub measurements: Vec<Measurement>,
    /// The sha256 of the source the spec was parsed from.
    pub source_hash: SourceHash,
}

impl Estimator {
    /// The block holding state element `i` and the element's index in it.
    pub fn block_of(&self, i: usize) -> Option<(&StateBlock, usize)> {
        self.states
            .iter()
            .find(|b| i >= b.offset && i < b.offset + b.len())
            .map(|b| (b, i - b.offset))
    }

    /// Total number of scalar states.
    pub fn state_len(&self) -> usize {
        self.states.iter().map(StateBlock::len).sum()
    }

    /// Total number of scalar parameter values.
    pub fn param_len(&self) -> usize {
        self.params.iter().map(|p| p.ty.len()).sum()
    }

    /// Total number of scalar input values.
    pub fn input_len(&self) -> usize {
        self.inputs.iter().map(|i| i.ty.len()).sum()
    }

    /// Offset of each parameter's first element in the flat parameter vector.
    pub fn param_offsets(&self) -> Vec<usize> {
        offsets(self.params.iter().map(|p| p.ty.len()))
    }

    /// Offset of each input's first element in the flat input vector.
    pub fn input_offsets(&self) -> Vec<usize> {
        offsets(self.inputs.iter().map(|i| i.ty.len()))
    }

    /// Flat default parameter vector.
    pub fn default_params(&self) -> Vec<f64> {
        self.params
            .iter()
            .flat_map(|p| p.default.iter().copied())
            .collect()
    }

    /// Flat initial state.
    pub fn initial_state(&self) -> Vec<f64> {
        self.states
            .iter()
            .flat_map(|s| s.init.iter().copied())
            .collect()
    }

    /// Diagonal of the initial covariance.
    pub fn initial_variance(&self) -> Vec<f64> {
        self.states
            .iter()
            .flat_map(|s| s.init_var.iter().copied())
            .collect()
    }

    /// Names of all state elements, in state-vector order.
    pub fn state_element_names(&self) -> Vec<String> {
        self.states
            .iter()
            .flat_map(|s| (0..s.len()).map(move |i| s.element_name(i)))
            .collect()
    }

    /// Total number of scalar measurement rows.
    pub fn row_count(&self) -> usize {
        self.measurements.iter().map(|m| m.ty.len()).sum()
    }

    pub fn state(&self, name: &str) -> Option<&StateBlock> {
        self.states.iter().find(|s| s.name == name)
    }

    pub fn measurement(&self, name: &str) -> Option<&Measurement> {
        self.measurements.iter().find(|m| m.name == name)
    }
}

fn offsets(lens: impl Iterator<Item = usize>) -> Vec<usize> {
    let mut acc = 0;
    lens.map(|n| {
        let o = acc;
        acc += n;
        o
    })
    .collect()
}

#[cfg(test)]
mod tests {
    use super::SourceHash;

    /// The FIPS 180-2 test vector, and the short form generated files print.
    #[test]
    fn the_source_hash_is_sha256() {
        let h = SourceHash::of(b"abc");
        let want = "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad";
        assert_eq!(h.hex(), want);
        assert_eq!(h.short(), &want[..16]);
        assert_eq!(format!("{h:?}"), format!("SourceHash({want})"));
    }
}
