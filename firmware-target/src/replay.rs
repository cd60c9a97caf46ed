//! Replays the log through the generated f32 tracking filter, in a runtime's order: every
//! 40 ms tick `predict(Te)`, then the gyro and accelerometer vector updates (rows x, y, z
//! each, fused), the magnetometer update when a magnetometer sample arrived, and the GPS
//! position and velocity updates when a fix arrived.
//!
//! The filter is the module the including module calls `filter` (`super::filter`): in the
//! firmware the generated Rust module `tracking`, its error-state twin `tracking_es`
//! (feature `error-state`) or, with feature `c-filter`, the generated C filter of
//! `c_filter.rs`, whose methods have the same names: the same calls either way.
//!
//! Shared by the firmware and the host tests (`tests/tests/firmware_qemu.rs` includes this
//! file and `log.rs` with `#[path]`, once per filter, each under a module that names its
//! `filter`), so both run the same calls in the same order.
//!
//! Each generated function is called through an `#[inline(never)]` wrapper (`filter_predict`,
//! `filter_gyro`, …), `#[no_mangle]` on the bare-metal target: the generated body is inlined
//! into its wrapper, so the ELF has one symbol per filter function to size and disassemble
//! (on the host the names stay mangled, so that one test binary can include this file for
//! two filters). The vector updates are
//! dispatched at run time (through a table indexed behind `black_box`), as a runtime fed
//! by a sensor queue would.

use core::hint::black_box;

use super::filter::{Filter, Innovation, Inputs, Reject};

use super::log::{Sample, TE};

/// A free-running tick counter (SysTick under QEMU `-icount`; none on the host).
pub trait Clock {
    /// The counter's width: elapsed ticks are taken modulo `MASK + 1`.
    const MASK: u32;
    /// The counter now (counting up).
    fn now(&mut self) -> u32;
    /// Ticks from `from` to `to`.
    fn elapsed(from: u32, to: u32) -> u32 {
        to.wrapping_sub(from) & Self::MASK
    }
}

/// No clock: every cost reads as zero (the host replay).
#[allow(dead_code)] // used by the host test only
pub struct NoClock;

impl Clock for NoClock {
    const MASK: u32 = 0;
    fn now(&mut self) -> u32 {
        0
    }
}

/// The measured functions: `predict`, then the vector updates the replay calls (each
/// reaches its rows' functions, which it runs one by one while states are inhibited).
pub const FUNCTIONS: [&str; 6] = [
    "filter_predict",
    "filter_gyro",
    "filter_accel",
    "filter_mag",
    "filter_gps_pos",
    "filter_gps_vel",
];

/// Index in [`FUNCTIONS`] of the first vector update.
const FIRST_VECTOR: usize = 1;

/// `x ← f(x)`, `P ← F P Fᵀ + Qd` over `dt`.
#[cfg_attr(target_os = "none", no_mangle)]
#[inline(never)]
pub fn filter_predict(f: &mut Filter, dt: f32) {
    f.predict(dt, &Inputs::default());
}

macro_rules! vector_wrappers {
    ($($name:ident = $method:ident),* $(,)?) => {
        $(
            #[doc = concat!("`Filter::", stringify!($method), "` (three rows fused) behind its own symbol.")]
            #[cfg_attr(target_os = "none", no_mangle)]
            #[inline(never)]
            pub fn $name(f: &mut Filter, y: [f32; 3]) -> [Result<Innovation, Reject>; 3] {
                f.$method(y)
            }
        )*
    };
}

vector_wrappers! {
    filter_gyro = update_gyro,
    filter_accel = update_accel,
    filter_mag = update_mag,
    filter_gps_pos = update_gps_pos,
    filter_gps_vel = update_gps_vel,
}

/// A three-row vector update.
type VectorUpdate = fn(&mut Filter, [f32; 3]) -> [Result<Innovation, Reject>; 3];

/// The vector updates, in [`FUNCTIONS`] order from [`FIRST_VECTOR`].
const VECTORS: [VectorUpdate; 5] = [
    filter_gyro,
    filter_accel,
    filter_mag,
    filter_gps_pos,
    filter_gps_vel,
];

/// Calls and ticks of one measured function.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FnCost {
    pub calls: u32,
    pub ticks: u64,
}

/// What a replay did and what it cost.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Report {
    /// Ticks replayed.
    pub steps: u32,
    /// Ticks with a magnetometer sample.
    pub mag_steps: u32,
    /// Ticks with a GPS fix.
    pub gps_steps: u32,
    /// Rows fused.
    pub accepted: u32,
    /// Rows rejected: non-finite measurement, non-positive or negative variance (the health
    /// check), gate, disabled, out of range.
    pub rejected: [u32; 5],
    /// Per function, in [`FUNCTIONS`] order.
    pub cost: [FnCost; 6],
    /// Ticks of the IMU part of every step (predict + 3 gyro + 3 accelerometer rows).
    pub imu_ticks: u64,
    /// Largest IMU part of one step.
    pub imu_ticks_max: u32,
    /// Ticks of the magnetometer rows, over the steps that have them.
    pub mag_ticks: u64,
    /// Largest magnetometer part of one step.
    pub mag_ticks_max: u32,
    /// Ticks of the six GPS rows, over the steps that have them.
    pub gps_ticks: u64,
    /// Largest GPS part of one step.
    pub gps_ticks_max: u32,
}

impl Report {
    fn count(&mut self, result: Result<Innovation, Reject>) {
        match result {
            Ok(_) => self.accepted += 1,
            Err(reason) => {
                let i = match reason {
                    Reject::NonFiniteMeasurement => 0,
                    Reject::NonPositiveVariance => 1,
                    Reject::Gate => 2,
                    Reject::Disabled => 3,
                    Reject::OutOfRange => 4,
                    Reject::NegativeVariance => 1,
                };
                if let Some(n) = self.rejected.get_mut(i) {
                    *n += 1;
                }
            }
        }
    }

    fn charge(&mut self, function: usize, ticks: u32) {
        if let Some(c) = self.cost.get_mut(function) {
            c.calls += 1;
            c.ticks += u64::from(ticks);
        }
    }
}

/// Runs the whole log through `filter`, timing every call with `clock`.
pub fn replay<C: Clock>(filter: &mut Filter, log: &[Sample], clock: &mut C) -> Report {
    let mut report = Report::default();
    for sample in log {
        report.steps += 1;
        let t0 = clock.now();
        filter_predict(filter, black_box(TE));
        let t1 = clock.now();
        let predict = C::elapsed(t0, t1);
        report.charge(0, predict);
        let imu = predict
            + timed_vector(filter, 0, sample.gyro, clock, &mut report)
            + timed_vector(filter, 1, sample.accel, clock, &mut report);
        report.imu_ticks += u64::from(imu);
        report.imu_ticks_max = report.imu_ticks_max.max(imu);
        if sample.mag_due {
            report.mag_steps += 1;
            let mag = timed_vector(filter, 2, sample.mag, clock, &mut report);
            report.mag_ticks += u64::from(mag);
            report.mag_ticks_max = report.mag_ticks_max.max(mag);
        }
        if sample.gps_due {
            report.gps_steps += 1;
            let gps = timed_vector(filter, 3, sample.gps_pos, clock, &mut report)
                + timed_vector(filter, 4, sample.gps_vel, clock, &mut report);
            report.gps_ticks += u64::from(gps);
            report.gps_ticks_max = report.gps_ticks_max.max(gps);
        }
    }
    report
}

/// Vector update `k` of [`VECTORS`] (chosen at run time, hidden from the optimiser),
/// counted and timed; returns its ticks.
fn timed_vector<C: Clock>(
    filter: &mut Filter,
    k: usize,
    y: [f32; 3],
    clock: &mut C,
    report: &mut Report,
) -> u32 {
    let update = VECTORS.get(black_box(k)).copied().unwrap_or(filter_gps_vel);
    let t0 = clock.now();
    let results = update(filter, y);
    let t1 = clock.now();
    let ticks = C::elapsed(t0, t1);
    for result in results {
        report.count(result);
    }
    report.charge(FIRST_VECTOR + k, ticks);
    ticks
}
