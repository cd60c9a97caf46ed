//! Printers: a filter's IR written out as source code, one printer per language. Rust
//! today ([`rust`]); a C99 printer sits beside it, reading the same IR.

pub mod rust;

pub use rust::{emit as emit_rust, EmitError, RustOptions};
