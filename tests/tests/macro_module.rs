//! The `estimator!` macro prints the module `generated`'s build script prints: an inline
//! copy of `estimator-spec/specs/tracking.est` expanded by the macro, against
//! `generated::f64::tracking`, bit for bit from construction through predictions, vector
//! and scalar updates and rejections. (A change to the shipped spec fails this test until
//! the copy below is updated to match; the copy is what exercises the macro's reading of
//! an inline spec, comments and doc comments included.)

use estimator_core::filter::RowResult;
use estimator_core::Filter;

mod inline {
    estimator_macros::estimator! {
        //! Tracking observer of the report (Table 3, §2.5.2): the 19-state filter to embed.
        //! Kinematic process model (MODEL.md), Euler step of period Te; every sensor parameter
        //! except the gyro bias is a constant fixed by calibration before flight. Process noise
        //! drives a, w and b_g only, as in MODEL.md (r, v and q move by the kinematics alone).

        estimator tracking;
        precision f64;
        /// IMU sample period [s] (25 Hz in the report).
        period Te = 0.04;

        /// Position in NED [m].
        state r: vec3 {
            init_var = 100.0;
        }
        /// Velocity in NED [m/s].
        state v: vec3 {
            init_var = 1.0;
        }
        /// Acceleration in NED [m/s²], a random walk.
        state a: vec3 {
            init_var = 1.0;
            noise density = 1.0;
        }
        /// Attitude: unit quaternion, scalar first, NED to body.
        state q: quat {
            init = [1, 0, 0, 0];
            init_var = 0.1;
        }
        /// Body rates [rad/s], a random walk.
        state w: vec3 {
            init_var = 0.1;
            noise density = 1.0;
        }
        /// Gyro bias [rad/s], Brownian motion.
        state b_g: vec3 {
            init_var = 1e-3;
            noise density = 1e-8;
        }

        /// Gravity [m/s²].
        param g0: scalar = 9.81;
        /// Earth magnetic field in NED, normalised (dip 63° below the horizon, Toulouse).
        param m_ned: vec3 = [cos(63 * pi / 180), 0, sin(63 * pi / 180)];
        /// Gyro gain and misalignment matrix (from calibration).
        param S_g: mat3x3 = [[1, 0, 0], [0, 1, 0], [0, 0, 1]];
        /// Accelerometer gain and misalignment matrix (from the sphere fit).
        param S_a: mat3x3 = [[1, 0, 0], [0, 1, 0], [0, 0, 1]];
        /// Accelerometer bias [m/s²] (from the sphere fit).
        param beta_a: vec3 = [0, 0, 0];

        process {
            r = r + Te * v;
            v = v + Te * a;
            q = q + Te / 2 * omega(w) * q;
        }

        /// Gyro (eq. 26): body rates through the gain matrix, plus the bias.
        measurement gyro: vec3 {
            model = S_g * w + b_g;
            variance = 1e-4;
            bound = 35; // plausibility [rad/s: 2000 °/s, a MEMS gyro's usual full scale]
            gate = 25; // innovation gate: ν² > 25·s (beyond 5σ) rejects
        }

        /// Accelerometer (eq. 24): specific force in body axes.
        measurement accel: vec3 {
            let g = [0, 0, g0];
            model = S_a * dcm(q) * (a - g) + beta_a;
            variance = 0.01;
            bound = 160; // plausibility [m/s²: 16 g, a MEMS accelerometer's usual full scale]
            gate = 25; // innovation gate: ν² > 25·s (beyond 5σ) rejects
        }

        /// Magnetometer after sphere calibration (eq. 22).
        measurement mag: vec3 {
            model = dcm(q) * m_ned;
            variance = 1e-3;
            bound = 10; // plausibility [the calibrated field has norm 1]
            gate = 25; // innovation gate: ν² > 25·s (beyond 5σ) rejects
        }

        /// GPS position in NED (eq. 29).
        measurement gps_pos: vec3 {
            model = r;
            variance = 4.0;
            bound = 1e7; // plausibility [m: beyond the Earth's radius from the origin]
            gate = 25; // innovation gate: ν² > 25·s (beyond 5σ) rejects
        }

        /// GPS velocity in NED (eq. 30).
        measurement gps_vel: vec3 {
            model = v;
            variance = 0.04;
            bound = 1000; // plausibility [m/s: above a civil receiver's 515 m/s limit]
            gate = 25; // innovation gate: ν² > 25·s (beyond 5σ) rejects
        }
    }
}

use generated::f64::tracking as shipped;
use inline::tracking as expanded;

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn result_bits(r: &RowResult<f64>) -> Result<(u64, u64), estimator_core::Reject> {
    r.map(|i| (i.nu.to_bits(), i.s.to_bits()))
}

fn same_results(a: &[RowResult<f64>], b: &[RowResult<f64>], what: &str) {
    let a: Vec<_> = a.iter().map(result_bits).collect();
    let b: Vec<_> = b.iter().map(result_bits).collect();
    assert_eq!(a, b, "{what}: results");
}

/// The two filters hold the same bits: state, packed covariance, every parameter.
fn same(a: &shipped::Filter, b: &expanded::Filter, what: &str) {
    assert_eq!(bits(a.state()), bits(b.state()), "{what}: state");
    assert_eq!(
        bits(a.covariance()),
        bits(b.covariance()),
        "{what}: covariance"
    );
    for k in 0.. {
        let Some(name) = a.param_name(k) else {
            assert_eq!(b.param_name(k), None, "{what}: parameter count");
            break;
        };
        assert_eq!(b.param_name(k), Some(name), "{what}: parameter {k}");
        let (pa, pb) = (a.param(name).unwrap_or(&[]), b.param(name).unwrap_or(&[]));
        assert_eq!(bits(pa), bits(pb), "{what}: parameter {name}");
    }
}

#[test]
fn same_names_layout_and_initial_values() {
    let (a, b) = (shipped::Filter::new(), expanded::Filter::new());
    assert_eq!(a.name(), b.name());
    assert_eq!(shipped::N_STATES, expanded::N_STATES);
    assert_eq!(shipped::N_ROWS, expanded::N_ROWS);
    for i in 0..shipped::N_STATES {
        assert_eq!(a.state_name(i), b.state_name(i));
    }
    for r in 0..shipped::N_ROWS {
        assert_eq!(a.row_name(r), b.row_name(r));
    }
    same(&a, &b, "new");
}

#[test]
fn bit_identical_over_predicts_and_updates() {
    let (mut a, mut b) = (shipped::Filter::new(), expanded::Filter::new());
    let mut accepted = 0;
    for step in 0..50 {
        let t = f64::from(step) * 0.04;
        let what = format!("step {step}");
        a.predict(0.04, &shipped::Inputs::default());
        b.predict(0.04, &expanded::Inputs::default());
        same(&a, &b, &format!("{what}, predict"));

        let gyro = [0.3 * t.sin(), -0.2 * t.cos(), 0.05];
        let results = a.update_gyro(gyro);
        accepted += results.iter().filter(|r| r.is_ok()).count();
        same_results(&results, &b.update_gyro(gyro), &what);
        let accel = [0.1 * t.cos(), 0.2, -9.81 + 0.1 * t.sin()];
        same_results(&a.update_accel(accel), &b.update_accel(accel), &what);
        if step % 3 == 0 {
            let mag = [0.45, 0.01 * t, 0.89];
            same_results(&a.update_mag(mag), &b.update_mag(mag), &what);
        }
        if step % 25 == 24 {
            let pos = [1.0 + t, -2.0, 0.5];
            same_results(&a.update_gps_pos(pos), &b.update_gps_pos(pos), &what);
            // One scalar row, and one rejected (not finite): state and P untouched.
            let (ra, rb) = (a.update_gps_vel_x(0.1), b.update_gps_vel_x(0.1));
            same_results(&[ra], &[rb], &what);
            let (ra, rb) = (a.update_gps_vel_y(f64::NAN), b.update_gps_vel_y(f64::NAN));
            assert!(ra.is_err());
            same_results(&[ra], &[rb], &what);
        }
        same(&a, &b, &format!("{what}, updates"));
    }
    // The updates did change the filters: most gyro rows were fused, not gated.
    assert!(accepted > 100, "{accepted} of 150 gyro rows accepted");
}
