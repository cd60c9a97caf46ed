//! Emitters: lowered filter programs written out as source code. Rust today; the programs
//! are target-neutral, so a C99 emitter can sit beside it.

mod names;
pub mod rust;

pub use rust::{emit as emit_rust, RankOneStyle, RustOptions};
