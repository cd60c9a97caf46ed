//! The filters generated from the specs in `estimator-spec/specs/` at build time, one
//! module per spec (`generated::tracking`, …) in the spec's precision, and every spec in
//! both precisions under [`f64`] and [`f32`] (`generated::f32::tracking` for firmware).
//!
//! `no_std`, no allocation, no panicking paths; math through `libm`.
#![no_std]

include!(concat!(env!("OUT_DIR"), "/filters.rs"));
