//! Every resource limit of the spec front end, in one place.
//!
//! A spec beyond a limit is rejected with a located diagnostic that names the limit,
//! never by running out of time, stack or memory. The limits keep the checker itself
//! fast on hostile input (a 100,000-digit literal, thousands of unknown names, a
//! 20,000-link `let` chain) and keep the code generator's work bounded: a spec the
//! checker accepts is small enough for `estc gen` to compile in a few seconds and a few
//! hundred MB. They are documented in `docs/spec-language.md` ("Limits").

/// Largest spec file, in bytes (the shipped specs are under 5 kB).
pub const MAX_SOURCE_LEN: usize = 1 << 20;

/// Longest numeric literal, in characters (digits, `.`, exponent). An `f64` needs at
/// most 17 significant digits; longer literals are refused before they are converted.
pub const MAX_LITERAL_LEN: usize = 100;

/// Deepest nesting of parentheses, brackets, calls and unary operators.
pub const MAX_NESTING: usize = 64;

/// Highest expression tree as written (a long chain `a + b + ...` is a deep tree).
pub const MAX_TREE_DEPTH: usize = 256;

/// Most `let`s in one block (the `process` blocks together count as one).
pub const MAX_LETS: usize = 256;

/// Highest expression tree once the `let`s it uses are substituted (a chain of `let`s,
/// each using the previous one, is as deep as the sum of their heights).
pub const MAX_ELABORATED_DEPTH: usize = 1024;

/// Most scalar operations one expression stands for once its `let`s are substituted and
/// its vector and matrix operations written out element by element (a product of two
/// `matN` counts `2·N³`).
pub const MAX_ELABORATED_SIZE: u64 = 100_000;

/// Largest absolute integer exponent of `x ^ n`, including the powers the simplifier
/// forms: `(x^a)^b` is `x^(a·b)`, and the factors of a product add up (the bound counts
/// `x^a · y^b` as `a + b`, as it does not know which bases are equal). The generator's
/// powers are `i32`; merging larger ones would saturate (an odd power could come out even).
pub const MAX_EXPONENT: i64 = 1024;

/// Largest number of elements of one declared type.
pub const MAX_TYPE_LEN: usize = 1024;

/// Most scalar states (the largest shipped spec has 40).
pub const MAX_STATES: usize = 64;

/// Longest measurement delay (`delay = …;`) (seconds). A GPS fix is 0.1–0.3 s old; the run
/// loop keeps this much of the past (and more) to fuse a late sample at its own time.
pub const MAX_DELAY: f64 = 5.0;

/// Most scalar measurement rows.
pub const MAX_ROWS: usize = 256;

/// Largest estimated generation cost (see `check/elaborated/cost.rs`): the products of
/// `F P Fᵀ` from the state elements each equation reads, plus per measurement row
/// `n·s + n(n+1)/2` for `u = P Hᵀ` and the rank-one correction (`n` states, `s` state
/// elements the row reads), plus each expression's size times the state elements it
/// reads (its derivatives). The 40-state `full` spec costs about 22,000; a dense
/// 24-state filter (every state driven by every other through a runtime matrix) about
/// 242,000, which `estc gen` generates in about 1.2 s and 350 MB on this 2-core machine
/// (a dense 32-state one, 705,000, took 3.6 s and 900 MB; 64 states 54 s and 5.9 GB).
pub const MAX_GENERATION_COST: u64 = 250_000;

/// At most this many errors of a file are kept (then one saying how many more).
pub const MAX_DIAGNOSTICS: usize = 100;

/// A diagnostic on a source line longer than this many bytes is printed without the
/// line (its location, label and notes only): the renderer prints whole lines.
pub const MAX_RENDERED_LINE: usize = 1000;

/// After this many errors the parser stops reading the file (one error says where) and
/// the checker does not run: a megabyte of `;` or `#` is a million errors otherwise.
pub const MAX_COLLECTED_DIAGNOSTICS: usize = 10_000;

/// Unknown names longer than this get no "did you mean" suggestion (the edit distance
/// is quadratic in the length).
pub const MAX_SUGGESTION_LEN: usize = 64;

/// Most scalar parameter values (the sum of the parameters' element counts); each is a
/// field of the generated `Params`.
pub const MAX_PARAM_VALUES: usize = 1024;

/// Most scalar input values.
pub const MAX_INPUT_VALUES: usize = 1024;

/// How many unreadable characters are blanked out and re-tokenised before giving up.
pub const MAX_LEX_RETRIES: usize = 32;
