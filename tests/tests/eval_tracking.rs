//! The evaluator on tracking.est against MODEL.md's formulas, typed out independently here.

mod common;

use common::*;
use estimator_tests::RandomCase;

/// C(q) of MODEL.md (NED → body), written out.
fn c_of_q([q0, q1, q2, q3]: [f64; 4]) -> [[f64; 3]; 3] {
    [
        [
            q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3,
            2.0 * (q1 * q2 + q0 * q3),
            2.0 * (q1 * q3 - q0 * q2),
        ],
        [
            2.0 * (q1 * q2 - q0 * q3),
            q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3,
            2.0 * (q2 * q3 + q0 * q1),
        ],
        [
            2.0 * (q1 * q3 + q0 * q2),
            2.0 * (q2 * q3 - q0 * q1),
            q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3,
        ],
    ]
}

fn mat_vec(m: &[f64], v: &[f64]) -> [f64; 3] {
    [0, 1, 2].map(|i| (0..3).map(|j| m[3 * i + j] * v[j]).sum())
}

fn c_vec(c: &[[f64; 3]; 3], v: &[f64]) -> [f64; 3] {
    [0, 1, 2].map(|i| (0..3).map(|j| c[i][j] * v[j]).sum())
}

fn assert_close(what: &str, got: &[f64], want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{what}");
    for (g, w) in got.iter().zip(want) {
        assert!(
            (g - w).abs() <= 1e-12 * (1.0 + w.abs()),
            "{what}: got {got:?}, want {want:?}"
        );
    }
}

#[test]
fn accelerometer_at_rest_and_level_reads_minus_g() {
    let m = tracking();
    let x = m.initial_state(); // a = 0, q = [1, 0, 0, 0]
    let params = m.default_params();
    let g0 = params[param_offset(&m, "g0")];
    assert_eq!(g0, 9.81);
    let got = m
        .eval_measurement(meas_index(&m, "accel"), &x, &params, &[])
        .expect("accel evaluates");
    assert_close("accel", &got, &[0.0, 0.0, -g0]);
}

#[test]
fn magnetometer_level_north_reads_the_field() {
    let m = tracking();
    let params = m.default_params();
    let got = m
        .eval_measurement(meas_index(&m, "mag"), &m.initial_state(), &params, &[])
        .expect("mag evaluates");
    let dip = 63f64.to_radians();
    assert_close("mag", &got, &[dip.cos(), 0.0, dip.sin()]);
}

#[test]
fn measurements_match_model_md_on_random_states() {
    let m = tracking();
    for seed in SEEDS {
        let case = RandomCase::new(&m, seed);
        let (x, p) = (case.x.as_slice(), case.params.as_slice());
        let s = |name| {
            &x[state_offset(&m, name)
                ..state_offset(&m, name) + m.state(name).map_or(0, |b| b.len())]
        };
        let par = |name: &str, n: usize| &p[param_offset(&m, name)..param_offset(&m, name) + n];
        let q: [f64; 4] = s("q").try_into().expect("quat");
        let c = c_of_q(q);
        let g0 = par("g0", 1)[0];
        let (a, w, b_g) = (s("a"), s("w"), s("b_g"));
        let a_minus_g = [a[0], a[1], a[2] - g0];
        let ca = c_vec(&c, &a_minus_g);
        let sa_ca = mat_vec(par("S_a", 9), &ca);
        let beta = par("beta_a", 3);
        let accel: Vec<f64> = (0..3).map(|i| sa_ca[i] + beta[i]).collect();
        let sg_w = mat_vec(par("S_g", 9), w);
        let gyro: Vec<f64> = (0..3).map(|i| sg_w[i] + b_g[i]).collect();
        let mag = c_vec(&c, par("m_ned", 3));
        let table: [(&str, Vec<f64>); 5] = [
            ("gyro", gyro),
            ("accel", accel),
            ("mag", mag.to_vec()),
            ("gps_pos", s("r").to_vec()),
            ("gps_vel", s("v").to_vec()),
        ];
        for (name, want) in table {
            let got = m
                .eval_measurement(meas_index(&m, name), x, p, &case.inputs)
                .expect("evaluates");
            assert_close(&format!("{name} seed {seed}"), &got, &want);
        }
    }
}

#[test]
fn process_matches_model_md_on_random_states() {
    let m = tracking();
    let dt = 0.04;
    for seed in SEEDS {
        let case = RandomCase::new(&m, seed);
        let x = case.x.as_slice();
        let got = m
            .eval_process(x, &case.params, &case.inputs, dt)
            .expect("process evaluates");
        let o = |name| state_offset(&m, name);
        let mut want = x.to_vec();
        for i in 0..3 {
            want[o("r") + i] = x[o("r") + i] + dt * x[o("v") + i];
            want[o("v") + i] = x[o("v") + i] + dt * x[o("a") + i];
        }
        let [q0, q1, q2, q3] = [0, 1, 2, 3].map(|i| x[o("q") + i]);
        let [p, q, r] = [0, 1, 2].map(|i| x[o("w") + i]);
        // Omega(w) q with Omega of MODEL.md, row by row.
        let om_q = [
            -p * q1 - q * q2 - r * q3,
            p * q0 + r * q2 - q * q3,
            q * q0 - r * q1 + p * q3,
            r * q0 + q * q1 - p * q2,
        ];
        for i in 0..4 {
            want[o("q") + i] = x[o("q") + i] + dt / 2.0 * om_q[i];
        }
        assert_close(&format!("process seed {seed}"), &got, &want);
    }
}
