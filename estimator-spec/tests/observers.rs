//! The observers of the report as specs (`specs/*.est`): each parses and checks, has the
//! state layout of its table in MODEL.md ("The observers", 1-based there, typed here
//! independently of the specs), the measurements, parameters and inputs the report
//! names, and sensor models that agree with MODEL.md's equations evaluated by hand at
//! random states. For `localisation`, the GPS delay model (eq. 27/28) equals the plain
//! model (eq. 29/30) with T = 0 and `r - T v + T²/2 a`, `v - T a` otherwise; for
//! `tracking_split`, no model couples the localisation and orientation parts. The `ahrs`
//! (issue 14, not the report's) is the orientation sub-filter with no acceleration input
//! and a heading-only magnetometer (`compass`): the turn about the vertical from the
//! attitude input `q_hat` to the state.

use estimator_spec::model::{Estimator, Type};

/// One state block as MODEL.md writes it: name, first and last state (1-based,
/// inclusive), type.
type Block = (&'static str, usize, usize, Type);

/// What a spec must be, from MODEL.md and the report.
struct Case {
    file: &'static str,
    name: &'static str,
    states: usize,
    layout: &'static [Block],
    measurements: &'static [&'static str],
    /// Measurements that are not 3-axis (`name`, type, rows, compass reference).
    other_rows: &'static [(&'static str, Type, &'static [&'static str], &'static str)],
    params: &'static [&'static str],
    inputs: &'static [&'static str],
}

const V3: Type = Type::Vector(3);
const M3: Type = Type::Matrix(3, 3);

/// r 1-3, v 4-6, a 7-9, q 10-13, w 14-16 (Table 3; "r, v, a, q, w 1-16" in Tables 1, 2, 4).
const KINEMATICS: [Block; 5] = [
    ("r", 1, 3, V3),
    ("v", 4, 6, V3),
    ("a", 7, 9, V3),
    ("q", 10, 13, Type::Quat),
    ("w", 14, 16, V3),
];

const fn kin(i: usize) -> Block {
    KINEMATICS[i]
}

const IMU_GPS: &[&str] = &["gyro", "accel", "mag", "gps_pos", "gps_vel"];

const CASES: &[Case] = &[
    Case {
        file: "tracking.est",
        name: "tracking",
        states: 19,
        layout: &[kin(0), kin(1), kin(2), kin(3), kin(4), ("b_g", 17, 19, V3)],
        measurements: IMU_GPS,
        other_rows: &[],
        params: &["g0", "m_ned", "S_g", "S_a", "beta_a"],
        inputs: &[],
    },
    // The error-state twin (issue 16): the same layout, models and noises.
    Case {
        file: "tracking_es.est",
        name: "tracking_es",
        states: 19,
        layout: &[kin(0), kin(1), kin(2), kin(3), kin(4), ("b_g", 17, 19, V3)],
        measurements: IMU_GPS,
        other_rows: &[],
        params: &["g0", "m_ned", "S_g", "S_a", "beta_a"],
        inputs: &[],
    },
    Case {
        file: "gyro_calibration.est",
        name: "gyro_calibration",
        states: 28,
        layout: &[
            kin(0),
            kin(1),
            kin(2),
            kin(3),
            kin(4),
            ("b_g", 17, 19, V3),
            ("s_g", 20, 28, M3),
        ],
        measurements: IMU_GPS,
        other_rows: &[],
        params: &["g0", "m_ned", "S_a", "beta_a"],
        inputs: &[],
    },
    Case {
        file: "calibration.est",
        name: "calibration",
        states: 34,
        layout: &[
            kin(0),
            kin(1),
            kin(2),
            kin(3),
            kin(4),
            ("l_a", 17, 22, Type::Vector(6)),
            ("s_g", 23, 31, M3),
            ("b_g", 32, 34, V3),
        ],
        measurements: IMU_GPS,
        other_rows: &[],
        params: &["g0", "m_ned", "K_a", "beta_a"],
        inputs: &[],
    },
    Case {
        file: "full.est",
        name: "full",
        states: 40,
        layout: &[
            kin(0),
            kin(1),
            kin(2),
            kin(3),
            kin(4),
            ("s_a", 17, 25, M3),
            ("beta_a", 26, 28, V3),
            ("s_g", 29, 37, M3),
            ("b_g", 38, 40, V3),
        ],
        measurements: IMU_GPS,
        other_rows: &[],
        params: &["g0", "m_ned"],
        inputs: &[],
    },
    Case {
        file: "localisation.est",
        name: "localisation",
        states: 9,
        layout: &[kin(0), kin(1), kin(2)],
        measurements: &["gps_pos", "gps_vel", "gps_pos_delayed", "gps_vel_delayed"],
        other_rows: &[],
        params: &["T"],
        inputs: &[],
    },
    // Localisation with the generated covariance safeguards (issue 16), no delayed rows.
    Case {
        file: "localisation_guarded.est",
        name: "localisation_guarded",
        states: 9,
        layout: &[kin(0), kin(1), kin(2)],
        measurements: &["gps_pos", "gps_vel"],
        other_rows: &[],
        params: &[],
        inputs: &[],
    },
    Case {
        file: "orientation.est",
        name: "orientation",
        states: 10,
        layout: &[("q", 1, 4, Type::Quat), ("w", 5, 7, V3), ("b_g", 8, 10, V3)],
        measurements: &["gyro", "accel", "mag"],
        other_rows: &[],
        params: &["g0", "m_ned", "S_g", "S_a", "beta_a"],
        inputs: &["a_in"],
    },
    // The error-state twin (issue 16).
    Case {
        file: "orientation_es.est",
        name: "orientation_es",
        states: 10,
        layout: &[("q", 1, 4, Type::Quat), ("w", 5, 7, V3), ("b_g", 8, 10, V3)],
        measurements: &["gyro", "accel", "mag"],
        other_rows: &[],
        params: &["g0", "m_ned", "S_g", "S_a", "beta_a"],
        inputs: &["a_in"],
    },
    Case {
        file: "ahrs.est",
        name: "ahrs",
        states: 10,
        layout: &[("q", 1, 4, Type::Quat), ("w", 5, 7, V3), ("b_g", 8, 10, V3)],
        measurements: &["gyro", "accel", "mag"],
        other_rows: &[("mag", Type::Scalar, &[""], "m_ned")],
        params: &["g0", "m_ned", "S_a", "beta_a"],
        inputs: &["q_hat"],
    },
    Case {
        file: "tracking_split.est",
        name: "tracking_split",
        states: 19,
        layout: &[kin(0), kin(1), kin(2), kin(3), kin(4), ("b_g", 17, 19, V3)],
        measurements: IMU_GPS,
        other_rows: &[],
        params: &["g0", "m_ned", "S_g", "S_a", "beta_a"],
        inputs: &["a_in"],
    },
];

fn load(file: &str) -> Estimator {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("specs")
        .join(file);
    match estimator_spec::load_file(&path) {
        Ok(e) => e,
        Err(d) => panic!("{file} does not check:\n{d}"),
    }
}

fn case(name: &str) -> &'static Case {
    CASES
        .iter()
        .find(|c| c.name == name)
        .unwrap_or_else(|| panic!("no case {name}"))
}

#[test]
fn every_shipped_spec_has_a_case() {
    // `shipped`'s own test holds SHIPPED to the files of `specs/`.
    let files: Vec<&str> = estimator_spec::shipped::SHIPPED
        .iter()
        .map(|s| s.file)
        .collect();
    let mut expected: Vec<&str> = CASES.iter().map(|c| c.file).collect();
    expected.sort();
    assert_eq!(files, expected);
}

#[test]
fn layouts_match_the_report_tables() {
    for c in CASES {
        let e = load(c.file);
        assert_eq!(e.name, c.name, "{}", c.file);
        assert_eq!(e.state_len(), c.states, "{}", c.file);
        let got: Vec<(&str, usize, usize, Type)> = e
            .states
            .iter()
            .map(|s| (s.name.as_str(), s.offset, s.len(), s.ty))
            .collect();
        let want: Vec<(&str, usize, usize, Type)> = c
            .layout
            .iter()
            .map(|&(n, first, last, ty)| (n, first - 1, last - first + 1, ty))
            .collect();
        assert_eq!(got, want, "{}", c.file);
        // The table covers the whole state vector without gaps.
        assert_eq!(c.layout.last().map(|b| b.2), Some(c.states), "{}", c.name);
    }
}

#[test]
fn measurements_params_and_inputs() {
    for c in CASES {
        let e = load(c.file);
        let names: Vec<&str> = e.measurements.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(names, c.measurements, "{}", c.file);
        for m in &e.measurements {
            let (ty, rows, compass) = match c.other_rows.iter().find(|o| o.0 == m.name) {
                Some(&(_, ty, rows, reference)) => (ty, rows.to_vec(), Some(reference)),
                None => (V3, vec!["x", "y", "z"], None),
            };
            assert_eq!(m.ty, ty, "{} {}", c.file, m.name);
            assert_eq!(m.rows, rows, "{} {}", c.file, m.name);
            let got = m
                .compass
                .as_ref()
                .map(|c| (c.reference.as_str(), c.attitude.as_str()));
            assert_eq!(got, compass.map(|r| (r, "q_hat")), "{} {}", c.file, m.name);
            assert_eq!(m.delay, 0.0, "{} {}", c.file, m.name);
        }
        let params: Vec<&str> = e.params.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(params, c.params, "{}", c.file);
        let inputs: Vec<(&str, Type)> = e.inputs.iter().map(|i| (i.name.as_str(), i.ty)).collect();
        let want: Vec<(&str, Type)> = c
            .inputs
            .iter()
            .map(|&n| (n, if n == "q_hat" { Type::Quat } else { V3 }))
            .collect();
        assert_eq!(inputs, want, "{}", c.file);
        assert_eq!(e.period.name, "Te", "{}", c.file);
        assert_eq!(e.period.default, 0.04, "{}", c.file);
    }
}

const IDENTITY: [f64; 9] = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];

/// Initial values: unit quaternion, gains identity, misalignments and biases zero; the
/// calibration states move as slow random walks (process noise, no equation); r, v and q
/// have no process noise (MODEL.md).
#[test]
fn initial_values_and_noises() {
    for c in CASES {
        let e = load(c.file);
        for s in &e.states {
            let want: Vec<f64> = match s.name.as_str() {
                "q" => vec![1.0, 0.0, 0.0, 0.0],
                "s_g" | "s_a" => IDENTITY.to_vec(),
                _ => vec![0.0; s.len()],
            };
            assert_eq!(s.init, want, "{} {}", c.file, s.name);
            // MODEL.md: noise on everything but the kinematic states r, v and q.
            let kinematic = matches!(s.name.as_str(), "r" | "v" | "q");
            assert_eq!(
                s.noise.is_none(),
                kinematic,
                "{} {}: process noise",
                c.file,
                s.name
            );
            assert!(s.init_var.iter().all(|&v| v > 0.0), "{} {}", c.file, s.name);
        }
        let moved: Vec<&str> = e
            .process
            .transitions
            .iter()
            .map(|t| e.states[t.state].name.as_str())
            .collect();
        let want: Vec<&str> = ["r", "v", "q"]
            .into_iter()
            .filter(|n| e.state(n).is_some())
            .collect();
        assert_eq!(moved, want, "{}", c.file);
    }
    let k_a = load("calibration.est");
    let k_a = k_a.params.iter().find(|p| p.name == "K_a").unwrap();
    assert_eq!(k_a.default, [1.0; 3]);
}

// ---- evaluating the models against MODEL.md by hand ----

/// A small deterministic generator (xorshift64*), uniform in [-1, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let bits = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11;
        bits as f64 / (1u64 << 52) as f64 - 1.0
    }

    fn vec(&mut self, n: usize) -> Vec<f64> {
        (0..n).map(|_| self.next()).collect()
    }
}

/// A random state: every element uniform, quaternion normalised, gain matrices near I.
fn random_state(e: &Estimator, rng: &mut Rng) -> Vec<f64> {
    let mut x = Vec::with_capacity(e.state_len());
    for s in &e.states {
        let mut v = rng.vec(s.len());
        if s.ty == Type::Quat {
            let n = v.iter().map(|a| a * a).sum::<f64>().sqrt();
            v.iter_mut().for_each(|a| *a /= n);
        }
        if s.name == "s_g" || s.name == "s_a" {
            v.iter_mut()
                .zip(IDENTITY)
                .for_each(|(a, i)| *a = i + 0.1 * *a);
        }
        x.extend(v);
    }
    x
}

fn block<'a>(e: &Estimator, x: &'a [f64], name: &str) -> &'a [f64] {
    let s = e.state(name).unwrap();
    &x[s.offset..s.offset + s.len()]
}

fn param<'a>(e: &Estimator, p: &'a [f64], name: &str) -> &'a [f64] {
    let i = e.params.iter().position(|q| q.name == name).unwrap();
    let o = e.param_offsets()[i];
    &p[o..o + e.params[i].ty.len()]
}

/// Random parameters: every element perturbed from its default (so a model that ignored
/// a parameter, or used it transposed, would show).
fn random_params(e: &Estimator, rng: &mut Rng) -> Vec<f64> {
    e.default_params()
        .into_iter()
        .map(|d| d + 0.1 * rng.next())
        .collect()
}

/// C(q) of MODEL.md, NED to body, written out.
fn dcm(q: &[f64]) -> [[f64; 3]; 3] {
    let (q0, q1, q2, q3) = (q[0], q[1], q[2], q[3]);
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

/// `m v` for a row-major 3x3 `m`.
fn mat_vec(m: &[f64], v: &[f64]) -> [f64; 3] {
    core::array::from_fn(|i| (0..3).map(|j| m[3 * i + j] * v[j]).sum())
}

fn flat(m: [[f64; 3]; 3]) -> [f64; 9] {
    core::array::from_fn(|k| m[k / 3][k % 3])
}

fn add(a: [f64; 3], b: &[f64]) -> [f64; 3] {
    core::array::from_fn(|i| a[i] + b[i])
}

fn assert_close(got: &[f64], want: &[f64], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}");
    for (g, w) in got.iter().zip(want) {
        assert!(
            (g - w).abs() <= 1e-12 * (1.0 + w.abs()),
            "{what}: {got:?} vs {want:?}"
        );
    }
}

/// The turn about the vertical from `q_hat` to `q`: `(R₁₀ − R₀₁)/2` of
/// `R = C(q)ᵀ C(q_hat)`, written out.
fn turn_about_vertical(q: &[f64], q_hat: &[f64]) -> Vec<f64> {
    let (c, h) = (dcm(q), dcm(q_hat));
    let r = |i: usize, j: usize| (0..3).map(|k| c[k][i] * h[k][j]).sum::<f64>();
    vec![(r(1, 0) - r(0, 1)) / 2.0]
}

/// The hand-written model of measurement `name` of spec `spec` (MODEL.md's sensor table).
fn by_hand(spec: &str, name: &str, e: &Estimator, x: &[f64], p: &[f64], u: &[f64]) -> Vec<f64> {
    if (spec, name) == ("ahrs", "mag") {
        return turn_about_vertical(block(e, x, "q"), u);
    }
    by_hand3(spec, name, e, x, p, u).to_vec()
}

/// [`by_hand`] for the 3-axis measurements.
fn by_hand3(spec: &str, name: &str, e: &Estimator, x: &[f64], p: &[f64], u: &[f64]) -> [f64; 3] {
    // An error-state twin has its additive spec's models.
    let spec = spec.strip_suffix("_es").unwrap_or(spec);
    let st = |n| block(e, x, n);
    let pa = |n| param(e, p, n);
    let c = || dcm(st("q"));
    let specific_force = |s_a: &[f64], a: &[f64], beta: &[f64]| {
        let g0 = pa("g0")[0];
        let f = [a[0], a[1], a[2] - g0];
        add(mat_vec(s_a, &mat_vec(&flat(c()), &f)), beta)
    };
    match (spec, name) {
        (_, "gps_pos") => core::array::from_fn(|i| st("r")[i]),
        (_, "gps_vel") => core::array::from_fn(|i| st("v")[i]),
        (_, "mag") => mat_vec(&flat(c()), pa("m_ned")),
        ("tracking" | "orientation" | "tracking_split", "gyro") => {
            add(mat_vec(pa("S_g"), st("w")), st("b_g"))
        }
        ("ahrs", "gyro") => add(mat_vec(&IDENTITY, st("w")), st("b_g")),
        ("ahrs", "accel") => specific_force(pa("S_a"), &[0.0; 3], pa("beta_a")),
        (_, "gyro") => add(mat_vec(st("s_g"), st("w")), st("b_g")),
        ("orientation" | "tracking_split", "accel") => specific_force(pa("S_a"), u, pa("beta_a")),
        ("full", "accel") => specific_force(st("s_a"), st("a"), st("beta_a")),
        ("calibration", "accel") => {
            // S_a = K_a + L_a: gains on the diagonal, l_a off it, row-major.
            let (k, l) = (pa("K_a"), st("l_a"));
            let s_a = [k[0], l[0], l[1], l[2], k[1], l[3], l[4], l[5], k[2]];
            specific_force(&s_a, st("a"), pa("beta_a"))
        }
        (_, "accel") => specific_force(pa("S_a"), st("a"), pa("beta_a")),
        ("localisation", "gps_pos_delayed") => {
            let t = pa("T")[0];
            core::array::from_fn(|i| st("r")[i] - t * st("v")[i] + t * t / 2.0 * st("a")[i])
        }
        ("localisation", "gps_vel_delayed") => {
            let t = pa("T")[0];
            core::array::from_fn(|i| st("v")[i] - t * st("a")[i])
        }
        _ => panic!("no hand model for {spec} {name}"),
    }
}

#[test]
fn sensor_models_match_model_md() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for c in CASES {
        let e = load(c.file);
        for trial in 0..20 {
            let x = random_state(&e, &mut rng);
            let p = random_params(&e, &mut rng);
            let u = rng.vec(e.input_len());
            for (m, meas) in e.measurements.iter().enumerate() {
                let got = e.eval_measurement(m, &x, &p, &u).unwrap();
                let want = by_hand(c.name, &meas.name, &e, &x, &p, &u);
                assert_close(&got, &want, &format!("{} {} #{trial}", c.name, meas.name));
            }
        }
    }
}

/// The process model of MODEL.md by hand: r + Te v, v + Te a, q + Te/2 Omega(w) q, the
/// rest unchanged.
#[test]
fn process_models_match_model_md() {
    let mut rng = Rng(0x0123_4567_89ab_cdef);
    for c in CASES {
        let e = load(c.file);
        let x = random_state(&e, &mut rng);
        let p = random_params(&e, &mut rng);
        let u = rng.vec(e.input_len());
        let te = 0.03;
        let got = e.eval_process(&x, &p, &u, te).unwrap();
        let mut want = x.clone();
        let mut set = |name: &str, value: &[f64]| {
            let s = e.state(name).unwrap();
            want[s.offset..s.offset + s.len()].copy_from_slice(value);
        };
        if e.state("r").is_some() {
            let (r, v, a) = (block(&e, &x, "r"), block(&e, &x, "v"), block(&e, &x, "a"));
            set("r", &add([te * v[0], te * v[1], te * v[2]], r));
            set("v", &add([te * a[0], te * a[1], te * a[2]], v));
        }
        if e.state("q").is_some() {
            let (q, w) = (block(&e, &x, "q"), block(&e, &x, "w"));
            let (p_, q_, r_) = (w[0], w[1], w[2]);
            let omega = [
                [0.0, -p_, -q_, -r_],
                [p_, 0.0, r_, -q_],
                [q_, -r_, 0.0, p_],
                [r_, q_, -p_, 0.0],
            ];
            let next: Vec<f64> = (0..4)
                .map(|i| q[i] + te / 2.0 * (0..4).map(|j| omega[i][j] * q[j]).sum::<f64>())
                .collect();
            set("q", &next);
        }
        assert_close(&got, &want, c.name);
    }
}

fn measurement_index(e: &Estimator, name: &str) -> usize {
    e.measurements.iter().position(|m| m.name == name).unwrap()
}

/// With T = 0 the delayed GPS models (eq. 27/28) are the plain ones (eq. 29/30), exactly.
#[test]
fn gps_delay_with_zero_delay_is_the_plain_model() {
    let e = load(case("localisation").file);
    let t = e.params.iter().find(|p| p.name == "T").unwrap();
    assert_eq!(t.ty, Type::Scalar);
    assert!(t.default[0] > 0.0, "the default delay is a real one");
    let mut rng = Rng(42);
    for _ in 0..50 {
        let x: Vec<f64> = rng.vec(9).into_iter().map(|v| 100.0 * v).collect();
        let p = [0.0];
        for (delayed, plain) in [
            ("gps_pos_delayed", "gps_pos"),
            ("gps_vel_delayed", "gps_vel"),
        ] {
            let d = e.eval_measurement(measurement_index(&e, delayed), &x, &p, &[]);
            let n = e.eval_measurement(measurement_index(&e, plain), &x, &p, &[]);
            assert_eq!(d.unwrap(), n.unwrap(), "{delayed} at T = 0");
        }
    }
}

/// With T ≠ 0: `r - T v + T²/2 a` and `v - T a`, at the default T and at random T.
#[test]
fn gps_delay_model_by_hand() {
    let e = load(case("localisation").file);
    let default_t = e.default_params()[0];
    let mut rng = Rng(7);
    for trial in 0..50 {
        let t = if trial == 0 {
            default_t
        } else {
            0.5 * (rng.next() + 1.0)
        };
        let x = rng.vec(9);
        let (r, v, a) = (&x[0..3], &x[3..6], &x[6..9]);
        let pos: Vec<f64> = (0..3)
            .map(|i| r[i] - t * v[i] + t * t / 2.0 * a[i])
            .collect();
        let vel: Vec<f64> = (0..3).map(|i| v[i] - t * a[i]).collect();
        let got_pos = e.eval_measurement(measurement_index(&e, "gps_pos_delayed"), &x, &[t], &[]);
        let got_vel = e.eval_measurement(measurement_index(&e, "gps_vel_delayed"), &x, &[t], &[]);
        assert_close(&got_pos.unwrap(), &pos, &format!("pos T = {t}"));
        assert_close(&got_vel.unwrap(), &vel, &format!("vel T = {t}"));
    }
}

/// The state blocks each function depends on, found by perturbing one element at a time.
fn dependencies<'a>(e: &'a Estimator, f: impl Fn(&[f64]) -> Vec<f64>, x: &[f64]) -> Vec<&'a str> {
    let base = f(x);
    e.states
        .iter()
        .filter(|s| {
            (s.offset..s.offset + s.len()).any(|k| {
                let mut xk = x.to_vec();
                xk[k] += 0.1;
                f(&xk) != base
            })
        })
        .map(|s| s.name.as_str())
        .collect()
}

/// Pairs (function, state block) where a function of one part reads a state of the other.
fn couplings(spec: &str) -> Vec<String> {
    const LOC: &[&str] = &["r", "v", "a"];
    let e = load(spec);
    let mut rng = Rng(99);
    let x = random_state(&e, &mut rng);
    let p = e.default_params();
    let u = rng.vec(e.input_len());
    let mut found = Vec::new();
    for s in &e.states {
        let next = |x: &[f64]| {
            let f = e.eval_process(x, &p, &u, 0.04).unwrap();
            f[s.offset..s.offset + s.len()].to_vec()
        };
        let own = LOC.contains(&s.name.as_str());
        for d in dependencies(&e, next, &x) {
            if LOC.contains(&d) != own {
                found.push(format!("process {} <- {d}", s.name));
            }
        }
    }
    for (m, meas) in e.measurements.iter().enumerate() {
        let h = |x: &[f64]| e.eval_measurement(m, x, &p, &u).unwrap();
        let deps = dependencies(&e, h, &x);
        if deps.iter().any(|d| LOC.contains(d)) && deps.iter().any(|d| !LOC.contains(d)) {
            found.push(format!("{} <- {deps:?}", meas.name));
        }
    }
    found
}

/// `tracking_split` decouples: no process equation and no measurement of one part reads
/// a state of the other (localisation r, v, a; orientation q, w, b_g). In `tracking` the
/// accelerometer (on the state a) couples them.
#[test]
fn tracking_split_has_no_coupling_between_the_parts() {
    assert_eq!(couplings("tracking_split.est"), Vec::<String>::new());
    assert_eq!(
        couplings("tracking.est"),
        [r#"accel <- ["a", "q"]"#.to_owned()]
    );
}
