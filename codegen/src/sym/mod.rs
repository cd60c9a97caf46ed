//! The symbolic core: a hash-consed scalar expression DAG.
//!
//! - [`graph`]: the arena ([`Graph`]), node kinds ([`Node`]), ids and free-symbol sets;
//! - [`simplify`]: the smart constructors that keep every node canonical;
//! - [`diff`]: memoised symbolic differentiation with exact structural zeros;
//! - [`eval`]: `f64` evaluation and substitution;
//! - [`print`](mod@print): readable infix text;
//! - [`cse`](mod@cse): lowering many roots at once to a straight-line [`Program`];
//! - [`ops`]: operation counts ([`OpCount`]).

pub mod cse;
pub mod diff;
pub mod eval;
pub mod graph;
pub mod ops;
pub mod print;
pub mod simplify;

pub use cse::{cse, Instr, Operand, Program};
pub use graph::{ExprId, Func, Graph, Node, Real, SymbolId};
pub use ops::OpCount;
