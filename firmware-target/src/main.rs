//! Cortex-M4F firmware (QEMU `mps2-an386`) embedding the generated f32 tracking filter
//! (or its error-state twin `tracking_es`, feature `error-state`).
//!
//! It replays the sensor log compiled into the image ([`log::LOG`], 20 s of the report's
//! box motion) through `generated::f32::tracking` ([`replay`]), then prints through
//! semihosting, one `key value…` line each (the host test parses them):
//! - `calib NOPS TICKS`: SysTick ticks for `NOPS` `nop`s, to convert ticks to instructions;
//! - `overhead SEGMENTS TICKS`: ticks of `SEGMENTS` empty timed segments (clock reads only);
//! - `steps`, `mag_steps`, `gps_steps`, `accepted`, `rejected` (by reason);
//! - `x I BITS` and `pdiag I BITS`: final state and covariance diagonal, as IEEE-754 bits
//!   in hex (exact comparison; no float formatting, which would link panicking code);
//! - `cost FUNCTION CALLS TICKS`, `imu|mag|gps STEPS TICKS MAX` (per part of a step);
//! - `filter_bytes N`: `size_of::<Filter>()` (the filter's RAM);
//! - with feature `c-filter`: `c_filter -OPT N`, the C compiler's optimisation and
//!   `sizeof(tracking_filter)` (equal to `filter_bytes` when the layouts agree);
//! - `done`.
//!
//! Ticks are SysTick ticks of the core clock. QEMU does not model cycles: run it with
//! `-icount shift=0` and its virtual clock advances 1 ns per executed instruction, so one
//! tick of the 25 MHz SysTick is 40 instructions (the `calib` line checks it). The cost
//! figures are then executed-instruction counts, not Cortex-M4 cycles.
#![no_std]
#![no_main]

#[cfg(feature = "c-filter")]
mod c_filter;
mod log;
mod replay;

use core::mem::size_of;

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
// The filter the image embeds, as `crate::filter` (what `replay.rs` calls): the generated
// f32 `tracking`, its C twin (feature `c-filter`) or the error-state twin `tracking_es`
// (feature `error-state`, Rust only, issue 16).
#[cfg(feature = "c-filter")]
use c_filter as filter;
#[cfg(all(not(feature = "c-filter"), not(feature = "error-state")))]
use generated::f32::tracking as filter;
#[cfg(all(not(feature = "c-filter"), feature = "error-state"))]
use generated::f32::tracking_es as filter;

use filter::Filter;
#[cfg(not(feature = "error-state"))]
use generated::f32::tracking::{Covariance, N_STATES};
#[cfg(feature = "error-state")]
use generated::f32::tracking_es::{Covariance, N_STATES};

use replay::Clock;

/// SysTick as a 24-bit up-counter.
struct SysTickClock(SYST);

impl SysTickClock {
    fn start(mut syst: SYST) -> Self {
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(SysTickClock::MASK);
        syst.clear_current();
        syst.enable_counter();
        SysTickClock(syst)
    }
}

impl Clock for SysTickClock {
    const MASK: u32 = 0x00ff_ffff;
    fn now(&mut self) -> u32 {
        // SysTick counts down from the reload value.
        !SYST::get_current() & Self::MASK
    }
}

/// `nop`s per calibration block and blocks run.
const CALIB_NOPS: u32 = 1000;
const CALIB_BLOCKS: u32 = 400;
/// Empty timed segments measured for the overhead line.
const OVERHEAD_SEGMENTS: u32 = 1000;

/// 1000 `nop`s: a known number of executed instructions.
#[inline(never)]
fn nops() {
    // SAFETY: `nop` has no effect on memory, registers or flags.
    unsafe {
        core::arch::asm!(
            ".rept 1000",
            "nop",
            ".endr",
            options(nomem, nostack, preserves_flags)
        );
    }
}

#[entry]
fn main() -> ! {
    // SAFETY: this is the only place that takes the core peripherals.
    let peripherals = unsafe { cortex_m::Peripherals::steal() };
    let mut clock = SysTickClock::start(peripherals.SYST);

    // Calibration: ticks for CALIB_BLOCKS × CALIB_NOPS nops (plus a few loop instructions).
    let t0 = clock.now();
    for _ in 0..CALIB_BLOCKS {
        nops();
    }
    let t1 = clock.now();
    hprintln!(
        "calib {} {}",
        CALIB_NOPS * CALIB_BLOCKS,
        SysTickClock::elapsed(t0, t1)
    );

    let mut overhead = 0u64;
    for _ in 0..OVERHEAD_SEGMENTS {
        let a = clock.now();
        let b = clock.now();
        overhead += u64::from(SysTickClock::elapsed(a, b));
    }
    hprintln!("overhead {} {}", OVERHEAD_SEGMENTS, overhead);

    let mut filter = Filter::new();
    let report = replay::replay(&mut filter, &log::LOG, &mut clock);

    hprintln!("steps {}", report.steps);
    hprintln!("mag_steps {}", report.mag_steps);
    hprintln!("gps_steps {}", report.gps_steps);
    hprintln!("accepted {}", report.accepted);
    let [nonfinite, nonpositive, gate, disabled, out_of_range] = report.rejected;
    hprintln!(
        "rejected {} {} {} {} {}",
        nonfinite,
        nonpositive,
        gate,
        disabled,
        out_of_range
    );
    for (i, x) in filter.state.x.iter().enumerate() {
        hprintln!("x {} {:08x}", i, x.to_bits());
    }
    for i in 0..N_STATES {
        let p = Covariance::slot(i, i)
            .and_then(|k| filter.cov.p.get(k))
            .copied()
            .unwrap_or(f32::NAN);
        hprintln!("pdiag {} {:08x}", i, p.to_bits());
    }
    for (name, c) in replay::FUNCTIONS.iter().zip(report.cost.iter()) {
        hprintln!("cost {} {} {}", name, c.calls, c.ticks);
    }
    hprintln!(
        "imu {} {} {}",
        report.steps,
        report.imu_ticks,
        report.imu_ticks_max
    );
    hprintln!(
        "mag {} {} {}",
        report.mag_steps,
        report.mag_ticks,
        report.mag_ticks_max
    );
    hprintln!(
        "gps {} {} {}",
        report.gps_steps,
        report.gps_ticks,
        report.gps_ticks_max
    );
    hprintln!("filter_bytes {}", size_of::<Filter>());
    #[cfg(feature = "c-filter")]
    hprintln!("c_filter {} {}", c_filter::C_OPT, c_filter::c_size());
    hprintln!("done");
    debug::exit(debug::EXIT_SUCCESS);
    loop {
        cortex_m::asm::wfi();
    }
}

#[panic_handler]
fn panic(_info: &core::panic::PanicInfo) -> ! {
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}
