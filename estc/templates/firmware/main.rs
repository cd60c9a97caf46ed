//! {{name}}: Cortex-M4F firmware (QEMU `mps2-an386`) running the `{{filter}}` filter,
//! generated in f32 from `filters/{{filter}}.est` by build.rs, on a simulated body
//! ([`motion`]) for ten seconds. Prints the result through semihosting and exits QEMU
//! with success when the filter found the attitude.
#![no_std]
#![no_main]

mod motion;

/// The filter: `OUT_DIR/{{filter}}.rs`, written by build.rs from the spec.
#[allow(non_snake_case, clippy::all)]
pub mod {{filter}} {
    estimator_core::include_filter!("{{filter}}");
}

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use {{filter}}::{Filter, Inputs};

const NAME: &str = env!("CARGO_PKG_NAME");
/// The spec's IMU period [s]: gyro and accelerometer every step.
const TE: f32 = 0.04;
/// Steps between magnetometer samples, between GPS fixes.
const MAG_EVERY: u32 = 3;
const GPS_EVERY: u32 = 25;
/// Ten seconds of samples.
const STEPS: u32 = 250;
/// The attitude error that counts as success [degrees].
const MAX_ERROR_DEG: f64 = 5.0;

#[entry]
fn main() -> ! {
    let mut filter = Filter::new();
    let mut body = motion::Body::new(1);
    let mut rejected = 0;
    for step in 1..=STEPS {
        body.advance(f64::from(TE));
        filter.predict(TE, &Inputs::default());
        rejected += count_rejected(filter.update_gyro(vector(body.gyro())));
        rejected += count_rejected(filter.update_accel(vector(body.accel())));
        if step % MAG_EVERY == 0 {
            rejected += count_rejected(filter.update_mag(vector(body.mag())));
        }
        if step % GPS_EVERY == 0 {
            rejected += count_rejected(filter.update_gps_pos(vector(body.gps_pos())));
            rejected += count_rejected(filter.update_gps_vel(vector(body.gps_vel())));
        }
    }

    let error = body.attitude_error_deg(filter.state.q().map(f64::from));
    hprintln!("{}: {} steps, {} rows rejected", NAME, STEPS, rejected);
    hprintln!("attitude error: {:.2} deg", error);
    if error < MAX_ERROR_DEG {
        hprintln!("ok");
        debug::exit(debug::EXIT_SUCCESS);
    } else {
        hprintln!("attitude error above {} deg", MAX_ERROR_DEG);
        debug::exit(debug::EXIT_FAILURE);
    }
    loop {
        cortex_m::asm::wfi();
    }
}

/// How many rows of one vector update the filter rejected (gated, out of range, …).
fn count_rejected<T, E, const N: usize>(results: [Result<T, E>; N]) -> u32 {
    results.iter().map(|r| u32::from(r.is_err())).sum()
}

fn vector(v: [f64; 3]) -> [f32; 3] {
    v.map(|c| c as f32)
}

#[panic_handler]
fn panic(_info: &core::panic::PanicInfo) -> ! {
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}
