//! The example spec `specs/tracking.est` parses, checks, and has the layout of MODEL.md
//! (Table 3 of the report: r 1-3, v 4-6, a 7-9, q 10-13, w 14-16, b_g 17-19, 1-based).

use estimator_spec::model::{NoiseKind, Precision, Type};

fn tracking() -> estimator_spec::model::Estimator {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/specs/tracking.est");
    match estimator_spec::load_file(std::path::Path::new(path)) {
        Ok(e) => e,
        Err(d) => panic!("tracking.est does not check:\n{d}"),
    }
}

#[test]
fn layout_matches_the_report() {
    let e = tracking();
    assert_eq!(e.name, "tracking");
    assert_eq!(e.precision, Precision::F64);
    assert_eq!(e.state_len(), 19);
    let layout: Vec<(&str, usize, Type)> = e
        .states
        .iter()
        .map(|s| (s.name.as_str(), s.offset, s.ty))
        .collect();
    assert_eq!(
        layout,
        [
            ("r", 0, Type::Vector(3)),
            ("v", 3, Type::Vector(3)),
            ("a", 6, Type::Vector(3)),
            ("q", 9, Type::Quat),
            ("w", 13, Type::Vector(3)),
            ("b_g", 16, Type::Vector(3)),
        ]
    );
}

#[test]
fn period_params_and_defaults() {
    let e = tracking();
    assert_eq!(e.period.name, "Te");
    assert_eq!(e.period.default, 0.04);
    let m = &e.params.iter().find(|p| p.name == "m_ned").unwrap().default;
    let dip = 63f64.to_radians();
    let expected = [dip.cos(), 0.0, dip.sin()];
    for (got, want) in m.iter().zip(expected) {
        assert!((got - want).abs() < 1e-15, "{m:?}");
    }
    let s_g = &e.params.iter().find(|p| p.name == "S_g").unwrap();
    assert_eq!(s_g.ty, Type::Matrix(3, 3));
    assert_eq!(s_g.default, [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
    assert_eq!(e.param_len(), 1 + 3 + 9 + 9 + 3);
    let q = e.state("q").unwrap();
    assert_eq!(q.init, [1.0, 0.0, 0.0, 0.0]);
    assert_eq!(q.init_var, [0.1; 4]);
    assert!(q.renormalize);
    assert!(!e.state("r").unwrap().renormalize);
    let noise = e.state("b_g").unwrap().noise.clone().unwrap();
    assert_eq!(noise.kind, NoiseKind::Density);
    assert_eq!(noise.values, [1e-8; 3]);
    assert_eq!(e.state("r").unwrap().init, [0.0; 3]);
}

#[test]
fn process_and_measurements() {
    let e = tracking();
    let with_equation: Vec<&str> = e
        .process
        .transitions
        .iter()
        .map(|t| e.states[t.state].name.as_str())
        .collect();
    assert_eq!(with_equation, ["r", "v", "q"]);
    let names: Vec<&str> = e.measurements.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["gyro", "accel", "mag", "gps_pos", "gps_vel"]);
    for m in &e.measurements {
        assert_eq!(m.rows, ["x", "y", "z"], "{}", m.name);
        assert_eq!(m.ty, Type::Vector(3));
    }
    assert_eq!(e.measurement("accel").unwrap().lets.len(), 1);
    assert_eq!(e.measurement("gps_pos").unwrap().variance, [4.0; 3]);
    // Every measurement gated beyond 5σ (ν² > 25·s).
    for m in &e.measurements {
        assert_eq!(m.gate, Some(25.0), "{}", m.name);
    }
    assert_eq!(e.row_count(), 15);
}

#[test]
fn docs_are_collected() {
    let e = tracking();
    assert!(
        e.doc.starts_with("Tracking observer of the report"),
        "{}",
        e.doc
    );
    assert_eq!(e.doc.lines().count(), 4);
    assert_eq!(e.state("r").unwrap().doc, "Position in NED [m].");
    assert_eq!(
        e.measurement("mag").unwrap().doc,
        "Magnetometer after sphere calibration (eq. 22)."
    );
}
