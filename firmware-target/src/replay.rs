//! Replays the log through the generated f32 tracking filter, in a runtime's order: every
//! 40 ms tick `predict(Te)`, then the gyro rows x, y, z, the accelerometer rows x, y, z,
//! the magnetometer rows x, y, z when a magnetometer sample arrived, and the GPS position
//! and velocity rows when a fix arrived.
//!
//! Shared by the firmware and the host test (`tests/tests/firmware_qemu.rs` includes this
//! file and `log.rs` with `#[path]`), so both run the same calls in the same order.
//!
//! Each generated function is called through a `#[no_mangle]`, `#[inline(never)]` wrapper
//! (`filter_predict`, `filter_gyro_x`, …): the generated body is inlined into its wrapper
//! and nowhere else, so the ELF has one symbol per filter function to size and disassemble.
//! Rows are dispatched at run time ([`fuse`], with the row hidden from the optimiser by
//! `black_box`), as a runtime fed by a sensor queue would.

use core::hint::black_box;

use generated::f32::tracking::{Filter, Innovation, Inputs, Reject, Row};

use crate::log::{Sample, TE};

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

/// The measured functions: `predict`, then the rows in [`Row::ALL`] order.
pub const FUNCTIONS: [&str; 16] = [
    "filter_predict",
    "filter_gyro_x",
    "filter_gyro_y",
    "filter_gyro_z",
    "filter_accel_x",
    "filter_accel_y",
    "filter_accel_z",
    "filter_mag_x",
    "filter_mag_y",
    "filter_mag_z",
    "filter_gps_pos_x",
    "filter_gps_pos_y",
    "filter_gps_pos_z",
    "filter_gps_vel_x",
    "filter_gps_vel_y",
    "filter_gps_vel_z",
];

/// `x ← f(x)`, `P ← F P Fᵀ + Qd` over `dt`.
#[no_mangle]
#[inline(never)]
pub fn filter_predict(f: &mut Filter, dt: f32) {
    f.predict(dt, &Inputs {});
}

macro_rules! row_wrappers {
    ($($row:ident => $name:ident = $method:ident),* $(,)?) => {
        $(
            #[doc = concat!("`Filter::", stringify!($method), "` behind its own symbol.")]
            #[no_mangle]
            #[inline(never)]
            pub fn $name(f: &mut Filter, y: f32) -> Result<Innovation, Reject> {
                f.$method(y)
            }
        )*

        /// Fuses one row chosen at run time (rows switched off in `Filter::rows` are
        /// rejected as `Disabled`, as `Filter::update_row` does).
        pub fn fuse(f: &mut Filter, row: Row, y: f32) -> Result<Innovation, Reject> {
            if !f.rows.contains(row) {
                return Err(Reject::Disabled);
            }
            match row {
                $(Row::$row => $name(f, y),)*
            }
        }
    };
}

row_wrappers! {
    GyroX => filter_gyro_x = update_gyro_x,
    GyroY => filter_gyro_y = update_gyro_y,
    GyroZ => filter_gyro_z = update_gyro_z,
    AccelX => filter_accel_x = update_accel_x,
    AccelY => filter_accel_y = update_accel_y,
    AccelZ => filter_accel_z = update_accel_z,
    MagX => filter_mag_x = update_mag_x,
    MagY => filter_mag_y = update_mag_y,
    MagZ => filter_mag_z = update_mag_z,
    GpsPosX => filter_gps_pos_x = update_gps_pos_x,
    GpsPosY => filter_gps_pos_y = update_gps_pos_y,
    GpsPosZ => filter_gps_pos_z = update_gps_pos_z,
    GpsVelX => filter_gps_vel_x = update_gps_vel_x,
    GpsVelY => filter_gps_vel_y = update_gps_vel_y,
    GpsVelZ => filter_gps_vel_z = update_gps_vel_z,
}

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
    /// Rows rejected: non-finite measurement, non-positive variance, gate, disabled.
    pub rejected: [u32; 4],
    /// Per function, in [`FUNCTIONS`] order.
    pub cost: [FnCost; 16],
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

const IMU_ROWS: [Row; 6] = [
    Row::GyroX,
    Row::GyroY,
    Row::GyroZ,
    Row::AccelX,
    Row::AccelY,
    Row::AccelZ,
];
const MAG_ROWS: [Row; 3] = [Row::MagX, Row::MagY, Row::MagZ];
const GPS_ROWS: [Row; 6] = [
    Row::GpsPosX,
    Row::GpsPosY,
    Row::GpsPosZ,
    Row::GpsVelX,
    Row::GpsVelY,
    Row::GpsVelZ,
];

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
        let mut imu = predict;
        let ys = [
            sample.gyro[0],
            sample.gyro[1],
            sample.gyro[2],
            sample.accel[0],
            sample.accel[1],
            sample.accel[2],
        ];
        for (&row, &y) in IMU_ROWS.iter().zip(ys.iter()) {
            imu += timed_fuse(filter, row, y, clock, &mut report);
        }
        report.imu_ticks += u64::from(imu);
        report.imu_ticks_max = report.imu_ticks_max.max(imu);
        if sample.mag_due {
            report.mag_steps += 1;
            let mut mag = 0;
            for (&row, &y) in MAG_ROWS.iter().zip(sample.mag.iter()) {
                mag += timed_fuse(filter, row, y, clock, &mut report);
            }
            report.mag_ticks += u64::from(mag);
            report.mag_ticks_max = report.mag_ticks_max.max(mag);
        }
        if sample.gps_due {
            report.gps_steps += 1;
            let ys = [
                sample.gps_pos[0],
                sample.gps_pos[1],
                sample.gps_pos[2],
                sample.gps_vel[0],
                sample.gps_vel[1],
                sample.gps_vel[2],
            ];
            let mut gps = 0;
            for (&row, &y) in GPS_ROWS.iter().zip(ys.iter()) {
                gps += timed_fuse(filter, row, y, clock, &mut report);
            }
            report.gps_ticks += u64::from(gps);
            report.gps_ticks_max = report.gps_ticks_max.max(gps);
        }
    }
    report
}

/// One row through [`fuse`], counted and timed; returns its ticks.
fn timed_fuse<C: Clock>(
    filter: &mut Filter,
    row: Row,
    y: f32,
    clock: &mut C,
    report: &mut Report,
) -> u32 {
    let t0 = clock.now();
    let result = fuse(filter, black_box(row), y);
    let t1 = clock.now();
    let ticks = C::elapsed(t0, t1);
    report.count(result);
    report.charge(1 + row.index(), ticks);
    ticks
}
