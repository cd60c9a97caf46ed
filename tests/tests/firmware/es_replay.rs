//! The firmware replay (`firmware-target/src/replay.rs`) over the error-state twin
//! `generated::f32::tracking_es`, the filter of the firmware's feature `error-state`: the
//! replay calls the module its parent names `filter`. Included by `firmware_qemu.rs` next
//! to its own replay of the additive filter (not part of `mod firmware`).

pub use generated::f32::tracking_es as filter;

use super::log;

#[path = "../../../firmware-target/src/replay.rs"]
#[allow(dead_code)]
#[allow(clippy::duplicate_mod)] // on purpose: the same replay as the additive filter's
pub mod replay;
