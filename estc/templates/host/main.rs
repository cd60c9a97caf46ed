//! {{name}}: the `{{filter}}` filter, generated from `filters/{{filter}}.est` by build.rs,
//! tracking a simulated body ([`motion`]) for a minute; prints the attitude error.

mod motion;

/// The filter: `OUT_DIR/{{filter}}.rs`, written by build.rs from the spec.
#[allow(non_snake_case, clippy::all)]
pub mod {{filter}} {
    estimator_core::include_filter!("{{filter}}");
}

use {{filter}}::{Filter, Inputs, Scalar};

/// The spec's IMU period [s]: gyro and accelerometer every step.
const TE: f64 = 0.04;
/// Steps between magnetometer samples, between GPS fixes.
const MAG_EVERY: u32 = 3;
const GPS_EVERY: u32 = 25;
/// One minute of samples.
const STEPS: u32 = 1500;

fn main() {
    let mut filter = Filter::new();
    let mut body = motion::Body::new(1);
    let mut rejected = 0;
    for step in 1..=STEPS {
        body.advance(TE);
        filter.predict(scalar(TE), &Inputs::default());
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

    let q = filter.state.q().map(f64::from);
    let bias = filter.state.b_g().map(f64::from);
    let t = f64::from(STEPS) * TE;
    let name = env!("CARGO_PKG_NAME");
    println!("{name}: {t} s of simulated motion, {rejected} rows rejected");
    println!("attitude error: {:.2}°", body.attitude_error_deg(q));
    let axes = ["x", "y", "z"];
    for ((axis, estimate), truth) in axes.iter().zip(bias).zip(motion::GYRO_BIAS) {
        println!("gyro bias {axis}: {estimate:+.4} rad/s (true {truth:+.4})");
    }
}

/// How many rows of one vector update the filter rejected (gated, out of range, …).
fn count_rejected<T, E, const N: usize>(results: [Result<T, E>; N]) -> usize {
    results.iter().filter(|r| r.is_err()).count()
}

fn scalar(v: f64) -> Scalar {
    v as Scalar
}

fn vector(v: [f64; 3]) -> [Scalar; 3] {
    v.map(scalar)
}
