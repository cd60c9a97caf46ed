//! The expression arena: node kinds, ids, hash-consing and free-symbol sets.
//!
//! Every expression lives in one [`Graph`] and is named by an [`ExprId`], the index of its
//! node in creation order. Nodes are hash-consed: building the same canonical node twice
//! returns the same id, so structural equality is id equality. A node's children always
//! have smaller ids than the node itself, which lets every pass (evaluation, derivative,
//! substitution, CSE) walk a sub-graph in increasing id order without recursion.
//!
//! The canonical forms the smart constructors maintain (see `simplify`) are:
//! - `Add { constant, terms }`: `constant + Σ coef·base`, at least one term and, when the
//!   constant is zero, at least two; bases sorted by id, distinct, never constants, sums or
//!   products with a coefficient other than one; coefficients non-zero.
//! - `Mul { coef, factors }`: `coef · Π base^power`, bases sorted by id, distinct, never
//!   constants or products; powers non-zero; coefficient non-zero; never a lone
//!   `1·x¹`, and never `c·(sum)` (a constant times a sum is distributed into the sum).

use std::collections::{HashMap, HashSet};
use std::fmt;
use std::hash::{BuildHasherDefault, Hash, Hasher};

/// The id of an expression node in a [`Graph`] (its index in creation order).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ExprId(pub(crate) u32);

impl ExprId {
    /// The index of the node in its graph.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// The id of a symbol: its index in creation order, also its slot in an evaluation
/// environment.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct SymbolId(pub(crate) u32);

impl SymbolId {
    /// The index of the symbol (its slot in an `env` slice).
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// An `f64` compared and hashed by its bits, so it can sit in a hash-consed node.
///
/// Constants built by the graph never hold `-0.0` (it is normalised to `0.0`).
#[derive(Clone, Copy, Debug)]
pub struct Real(pub f64);

impl Real {
    /// The value.
    pub fn get(self) -> f64 {
        self.0
    }
}

impl PartialEq for Real {
    fn eq(&self, other: &Self) -> bool {
        self.0.to_bits() == other.0.to_bits()
    }
}

impl Eq for Real {}

impl Hash for Real {
    fn hash<H: Hasher>(&self, state: &mut H) {
        self.0.to_bits().hash(state);
    }
}

/// An elementary function of one argument.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Func {
    Sqrt,
    Sin,
    Cos,
    Tan,
    Exp,
    Ln,
}

impl Func {
    /// The function's usual name (`sqrt`, `sin`, ..., `ln`).
    pub fn name(self) -> &'static str {
        match self {
            Func::Sqrt => "sqrt",
            Func::Sin => "sin",
            Func::Cos => "cos",
            Func::Tan => "tan",
            Func::Exp => "exp",
            Func::Ln => "ln",
        }
    }

    /// Applies the function to an `f64`.
    pub fn apply(self, x: f64) -> f64 {
        match self {
            Func::Sqrt => x.sqrt(),
            Func::Sin => x.sin(),
            Func::Cos => x.cos(),
            Func::Tan => x.tan(),
            Func::Exp => x.exp(),
            Func::Ln => x.ln(),
        }
    }
}

impl fmt::Display for Func {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One hash-consed expression node (see the module docs for the canonical forms).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Node {
    /// A constant.
    Const(Real),
    /// A free symbol.
    Symbol(SymbolId),
    /// `constant + Σ coef · base`.
    Add {
        constant: Real,
        terms: Vec<(ExprId, Real)>,
    },
    /// `coef · Π base ^ power`.
    Mul {
        coef: Real,
        factors: Vec<(ExprId, i32)>,
    },
    /// `f(arg)`.
    Func(Func, ExprId),
}

impl Node {
    /// The node's children, in their canonical order.
    pub fn children(&self) -> Vec<ExprId> {
        match self {
            Node::Const(_) | Node::Symbol(_) => Vec::new(),
            Node::Add { terms, .. } => terms.iter().map(|&(e, _)| e).collect(),
            Node::Mul { factors, .. } => factors.iter().map(|&(e, _)| e).collect(),
            Node::Func(_, a) => vec![*a],
        }
    }
}

/// A small, fast, deterministic hasher (the `FxHash` mix) for the intern and memo tables.
/// The tables are only looked up, never iterated, so output never depends on it.
#[derive(Default, Clone, Copy)]
pub(crate) struct FxHasher(u64);

impl Hasher for FxHasher {
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut buf = [0u8; 8];
            buf[..chunk.len()].copy_from_slice(chunk);
            self.write_u64(u64::from_le_bytes(buf));
        }
    }

    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }

    fn write_u32(&mut self, v: u32) {
        self.write_u64(u64::from(v));
    }

    fn write_usize(&mut self, v: usize) {
        self.write_u64(v as u64);
    }

    fn write_i32(&mut self, v: i32) {
        self.write_u64(u64::from(v as u32));
    }

    fn write_u8(&mut self, v: u8) {
        self.write_u64(u64::from(v));
    }

    fn finish(&self) -> u64 {
        self.0
    }
}

pub(crate) type FxMap<K, V> = HashMap<K, V, BuildHasherDefault<FxHasher>>;
pub(crate) type FxSet<K> = HashSet<K, BuildHasherDefault<FxHasher>>;

/// A set of symbols as a bitset (one bit per `SymbolId`).
pub(crate) type SymSet = Box<[u64]>;

fn union(a: &[u64], b: &[u64]) -> Vec<u64> {
    let (long, short) = if a.len() >= b.len() { (a, b) } else { (b, a) };
    let mut out = long.to_vec();
    for (o, s) in out.iter_mut().zip(short) {
        *o |= s;
    }
    out
}

/// An arena of hash-consed scalar expression nodes.
#[derive(Clone, Debug, Default)]
pub struct Graph {
    pub(crate) nodes: Vec<Node>,
    pub(crate) deps: Vec<SymSet>,
    intern: FxMap<Node, ExprId>,
    symbols: Vec<(String, ExprId)>,
    pub(crate) diff_memo: FxMap<(ExprId, SymbolId), ExprId>,
}

impl Graph {
    /// An empty graph.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of nodes created so far.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the graph holds no node.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Creates a new symbol (a fresh [`SymbolId`] at every call; names may repeat).
    pub fn symbol(&mut self, name: &str) -> ExprId {
        let sid = SymbolId(self.symbols.len() as u32);
        let id = self.intern(Node::Symbol(sid));
        self.symbols.push((name.to_owned(), id));
        id
    }

    /// The symbol an expression is, if it is one.
    pub fn symbol_id(&self, e: ExprId) -> Option<SymbolId> {
        match self.node(e) {
            Node::Symbol(s) => Some(*s),
            _ => None,
        }
    }

    /// The expression of a symbol. Unknown ids give `None`.
    pub fn symbol_expr(&self, s: SymbolId) -> Option<ExprId> {
        self.symbols.get(s.index()).map(|(_, e)| *e)
    }

    /// The name a symbol was created with (`"?"` for an id from another graph).
    pub fn symbol_name(&self, s: SymbolId) -> &str {
        self.symbols.get(s.index()).map_or("?", |(n, _)| n.as_str())
    }

    /// Number of symbols created so far.
    pub fn symbol_count(&self) -> usize {
        self.symbols.len()
    }

    /// The node of an expression.
    ///
    /// An id that does not come from this graph gives the constant `NaN` node's contents
    /// rather than panicking.
    pub fn node(&self, e: ExprId) -> &Node {
        const NAN: Node = Node::Const(Real(f64::NAN));
        self.nodes.get(e.index()).unwrap_or(&NAN)
    }

    /// The value of a constant expression.
    pub fn as_const(&self, e: ExprId) -> Option<f64> {
        match self.node(e) {
            Node::Const(v) => Some(v.get()),
            _ => None,
        }
    }

    /// Whether the expression is the constant zero node.
    pub fn is_zero(&self, e: ExprId) -> bool {
        self.as_const(e) == Some(0.0)
    }

    /// Whether the expression is the constant one node.
    pub fn is_one(&self, e: ExprId) -> bool {
        self.as_const(e) == Some(1.0)
    }

    /// Whether `e` depends on symbol `s`.
    pub fn depends_on_symbol(&self, e: ExprId, s: SymbolId) -> bool {
        let word = s.index() / 64;
        self.deps
            .get(e.index())
            .and_then(|d| d.get(word))
            .is_some_and(|w| w >> (s.index() % 64) & 1 == 1)
    }

    /// The free symbols of `e`, sorted.
    pub fn depends_on(&self, e: ExprId) -> Vec<SymbolId> {
        let Some(set) = self.deps.get(e.index()) else {
            return Vec::new();
        };
        let mut out = Vec::new();
        for (w, bits) in set.iter().enumerate() {
            let mut b = *bits;
            while b != 0 {
                let i = b.trailing_zeros() as usize;
                out.push(SymbolId((w * 64 + i) as u32));
                b &= b - 1;
            }
        }
        out
    }

    /// Interns a node that is already in canonical form.
    pub(crate) fn intern(&mut self, node: Node) -> ExprId {
        if let Some(&id) = self.intern.get(&node) {
            return id;
        }
        let deps: SymSet = match &node {
            Node::Const(_) => Box::new([]),
            Node::Symbol(s) => {
                let mut v = vec![0u64; s.index() / 64 + 1];
                v[s.index() / 64] = 1 << (s.index() % 64);
                v.into_boxed_slice()
            }
            Node::Func(_, a) => self.deps.get(a.index()).cloned().unwrap_or_default(),
            other => {
                let mut acc: Vec<u64> = Vec::new();
                for c in other.children() {
                    acc = union(&acc, self.deps.get(c.index()).map_or(&[], |d| &d[..]));
                }
                acc.into_boxed_slice()
            }
        };
        let id = ExprId(self.nodes.len() as u32);
        self.nodes.push(node.clone());
        self.deps.push(deps);
        self.intern.insert(node, id);
        id
    }

    /// The ids reachable from `roots` (roots included), in increasing order, so that
    /// children come before parents. `keep` prunes: a node for which it is false is
    /// neither returned nor descended into.
    pub(crate) fn reachable(&self, roots: &[ExprId], keep: impl Fn(ExprId) -> bool) -> Vec<ExprId> {
        // A hash set, not a dense bitmap: the cost stays proportional to the nodes visited
        // (a pruned derivative walk touches few nodes of a large graph).
        let mut seen: FxSet<ExprId> = FxSet::default();
        let mut stack: Vec<ExprId> = Vec::new();
        let mut out = Vec::new();
        for &r in roots {
            if r.index() < self.nodes.len() && keep(r) && seen.insert(r) {
                stack.push(r);
            }
        }
        while let Some(e) = stack.pop() {
            out.push(e);
            for c in self.nodes[e.index()].children() {
                if c.index() < self.nodes.len() && keep(c) && seen.insert(c) {
                    stack.push(c);
                }
            }
        }
        out.sort_unstable();
        out
    }
}
