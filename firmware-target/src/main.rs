//! Cortex-M4F firmware (QEMU `mps2-an386`) that embeds the generated filters.
//! For now it only boots and reports through semihosting; the replay of a sensor log
//! through the generated tracking filter comes with the firmware issue.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};

#[entry]
fn main() -> ! {
    hprintln!("firmware-target: booted");
    debug::exit(debug::EXIT_SUCCESS);
    loop {}
}

#[panic_handler]
fn panic(_info: &core::panic::PanicInfo) -> ! {
    debug::exit(debug::EXIT_FAILURE);
    loop {}
}
