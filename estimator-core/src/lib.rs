//! What every generated filter module shares, and what the IR interpreter implements too.
//!
//! `no_std`, no `alloc`, no panicking paths. A generated module (and a user's crate that
//! includes one) depends on this crate only:
//! - [`Reject`] and [`Innovation`]: what a scalar row update returns;
//! - [`Mask`] (states to inhibit, rows to fuse) and [`Schedule`] (decimation);
//! - [`Scalar`] and [`math`]: the arithmetic of `f32` and `f64`, with the correctly
//!   rounded square root (`vsqrt.f32` on hard-float ARM);
//! - [`correct`]: the covariance correction that inhibited states (and the looped, smaller
//!   flash form of a row) go through, and quaternion renormalisation;
//! - [`horizon::Ring`]: the fixed-capacity buffer of a fusion horizon (measurements that
//!   arrive late, fused at their own time), and [`compass::heading_error`]: a
//!   magnetometer sample as the yaw error it measures (heading-only fusion, `compass =
//!   …;` in a spec);
//! - [`frames::dcm`]: MODEL.md's `C(q)`, NED to body, once;
//! - [`safeguard`]: covariance safeguards (a block reset, variances reset after a long
//!   prediction, floors and ceilings), each keeping P positive semi-definite;
//! - [`Filter`]: the object-safe view of any filter — a generated module or the
//!   interpreter — by names and indices;
//! - [`include_filter!`]: a module a build script generated into `OUT_DIR` (`estc-build`),
//!   included in your crate.
#![no_std]

pub mod compass;
pub mod correct;
pub mod filter;
pub mod frames;
pub mod horizon;
mod include;
pub mod mask;
pub mod math;
pub mod outcome;
pub mod safeguard;
pub mod scalar;

pub use filter::{Filter, Span};
pub use mask::{Mask, Schedule};
pub use outcome::{Innovation, Reject};
pub use scalar::Scalar;
