//! The import on the two real logs of `tests/data/ulog/` (see its README). Expected
//! counts, times and coordinates were read independently with pyulog (PX4's Python
//! parser): the bench log's `sensor_combined` has 17,070 messages over 68.879 s and 6,759
//! distinct magnetometer times, the first 5.2 ms before the first gyro sample; the SITL
//! log's `vehicle_gps_position` has 423 3-D fixes (all with `vel_ned_valid`), the first
//! at 47.3977418° N, 8.5455939° E, 488.005 m, 9.172 s after the first gyro sample, and
//! its altitude goes up to 490.187 m.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use super::*;
use crate::math::{dcm, mat_vec, norm, sub, V3};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/ulog")
        .join(name)
}

fn bench() -> &'static Import {
    static B: OnceLock<Import> = OnceLock::new();
    B.get_or_init(|| import(&data("sample.ulg"), false).expect("the bench log imports"))
}

fn sitl() -> &'static Import {
    static S: OnceLock<Import> = OnceLock::new();
    S.get_or_init(|| import(&data("sample_px4_events.ulg"), false).expect("the SITL log imports"))
}

fn sensor<'a>(i: &'a Import, name: &str) -> &'a SensorSummary {
    i.summary
        .sensors
        .iter()
        .find(|s| s.name == name)
        .unwrap_or_else(|| panic!("no {name} in {:?}", i.summary))
}

#[test]
fn both_logs_import_with_their_sample_counts_rates_and_topics() {
    // (log, sensor, count, rate [Hz], topic); rates are (count − 1)/span.
    let cases: &[(&Import, &str, usize, f64, &str)] = &[
        (
            bench(),
            "gyro",
            17_070,
            17_069.0 / 68.879,
            "sensor_combined",
        ),
        (
            bench(),
            "accel",
            17_070,
            17_069.0 / 68.879,
            "sensor_combined",
        ),
        (bench(), "mag", 6_758, 98.2, "sensor_combined"),
        (sitl(), "gyro", 7_783, 250.0, "sensor_combined"),
        (sitl(), "mag", 458, 14.7, "vehicle_magnetometer"),
        (sitl(), "gps_pos", 423, 19.2, "vehicle_gps_position"),
        (sitl(), "gps_vel", 423, 19.2, "vehicle_gps_position"),
    ];
    for (log, name, count, rate, topic) in cases {
        let s = sensor(log, name);
        assert_eq!((s.count, s.topic), (*count, *topic), "{s:?}");
        assert!(
            (s.rate_hz - rate).abs() < 0.05 * rate,
            "{s:?}: {rate} Hz expected"
        );
        assert_eq!(log.log.of(name).count(), *count, "{name} rows");
    }
    assert!((bench().summary.duration - 68.879).abs() < 1e-3);
    assert!(bench().summary.origin.is_none(), "the bench log has no GPS");
    assert!(bench()
        .summary
        .notes
        .iter()
        .any(|n| n.contains("no 3-D GPS fix")));
    assert!(!bench().summary.notes.iter().any(|n| n.contains("gap")));
    let mut gappy = SensorLog::default();
    for t in [0.0, 0.004, 0.008, 3.008, 3.012] {
        gappy.push(t, "gyro", [0.0; 3]);
    }
    let note = gyro_gap_note(&gappy).expect("a 3 s gap");
    assert!(note.contains("a gap of 3 s after t = 0.008 s"), "{note}");
    // Rows are in time order from t = 0 (the first gyro sample).
    for i in [bench(), sitl()] {
        assert!(i.log.samples.windows(2).all(|w| w[0].t <= w[1].t));
        assert_eq!(i.log.samples.first().map(|s| s.t), Some(0.0));
    }
}

/// The mean accelerometer reading over the first second (the board at rest).
fn rest_accel(i: &Import) -> V3 {
    let at_rest: Vec<V3> = i
        .log
        .of("accel")
        .filter(|s| s.t < 1.0)
        .map(|s| s.v)
        .collect();
    let n = at_rest.len() as f64;
    at_rest.iter().fold([0.0; 3], |m, v| {
        [m[0] + v[0] / n, m[1] + v[1] / n, m[2] + v[2] / n]
    })
}

#[test]
fn at_rest_the_accelerometer_reads_minus_g_on_body_z_in_the_onboard_attitude() {
    for (name, i) in [("bench", bench()), ("sitl", sitl())] {
        let a = rest_accel(i);
        assert!(a[2] < -9.5 && (norm(a) - 9.81).abs() < 0.2, "{name}: {a:?}");
        // The onboard attitude's C(q) applied to gravity gives that reading: the
        // quaternion is MODEL.md's (NED to body) as PX4 logs it.
        let r = i.reference.as_ref().expect("reference");
        let k = r.t.partition_point(|&t| t < 0.5);
        let q = [0, 1, 2, 3].map(|c| r.rows[k][c]);
        let expected = mat_vec(&dcm(q), [0.0, 0.0, -norm(a)]);
        let angle = (crate::math::dot(a, expected) / (norm(a) * norm(a))).acos();
        assert!(angle.to_degrees() < 1.0, "{name}: {a:?} vs {expected:?}");
    }
    // The bench board sits tilted (pyulog: a mean of [1.108, −0.494, −9.622] over the
    // first 1.5 s): the check above is not a level board's trivial one.
    let a = rest_accel(bench());
    assert!(a[0] > 1.0 && a[1] < -0.4, "{a:?}");
}

#[test]
fn the_field_is_normalised_and_its_dip_matches_the_onboard_attitude() {
    for (name, i, scale) in [("bench", bench(), 0.481_947_57), ("sitl", sitl(), 0.4807)] {
        let m_scale = i.summary.mag_scale.expect("a magnetometer");
        assert!((m_scale - scale).abs() < 1e-4, "{name}: {m_scale}");
        let norms: Vec<f64> = i.log.of("mag").map(|s| norm(s.v)).collect();
        let med = median(norms).expect("norms");
        assert!((med - 1.0).abs() < 1e-9, "{name}: median norm {med}");
        let f = i.field.as_ref().expect("a field");
        let (g, a) = (
            f.dip_gravity_deg.expect("dip"),
            f.dip_attitude_deg.expect("dip"),
        );
        assert!((g - a).abs() < 0.5, "{name}: {f:?}");
        assert!((55.0..70.0).contains(&f.dip_deg), "{name}: {f:?}");
        assert!((norm(f.m_ned) - 1.0).abs() < 1e-12);
        assert!(f.rest_samples > 100, "{name}: {f:?}");
    }
    let cfg = run_config(bench().field.as_ref(), false);
    let parsed = crate::run::RunConfig::from_toml(&cfg).expect("the written config parses");
    let mut f = crate::filter::by_name("tracking").expect("tracking");
    parsed
        .apply(&mut *f)
        .expect("applies to the tracking filter");
    assert_eq!(f.param("q_a"), Some(&[0.0; 3][..]));
}

#[test]
fn the_sitl_gps_is_in_ned_about_the_first_fix() {
    let i = sitl();
    let o = i.summary.origin.expect("an origin");
    assert!((o.lat.to_degrees() - 47.397_741_8).abs() < 1e-9, "{o:?}");
    assert!((o.lon.to_degrees() - 8.545_593_9).abs() < 1e-9, "{o:?}");
    assert!((o.h - 488.005).abs() < 1e-3, "{o:?}");
    let pos: Vec<&crate::log::Sample> = i.log.of("gps_pos").collect();
    assert!((pos[0].t - 9.172).abs() < 1e-6, "{}", pos[0].t);
    assert_eq!(pos[0].v, [0.0, 0.0, 0.0]);
    // Hovering about the take-off point: within a metre horizontally, up to the
    // 2.18 m of the altitude's range (490.187 − 488.005 m), never below the ground.
    for s in &pos {
        let horizontal = s.v[0].hypot(s.v[1]);
        assert!(horizontal < 1.0 && (-2.2..0.1).contains(&s.v[2]), "{s:?}");
    }
    let lowest = pos.iter().map(|s| s.v[2]).fold(f64::INFINITY, f64::min);
    assert!((lowest + 2.182).abs() < 0.01, "{lowest}");
    // The onboard local position, shifted to the first fix, follows the GPS (EKF2 also
    // fuses the barometer: within 0.5 m).
    let r = i.reference.as_ref().expect("reference");
    let cols: Vec<usize> = (0..3)
        .map(|c| r.column(&format!("r_{c}")).expect("r"))
        .collect();
    let mut compared = 0;
    for s in pos.iter().step_by(20) {
        let onboard = [0, 1, 2].map(|c| r.at(cols[c], s.t).unwrap_or(f64::NAN));
        if onboard.iter().all(|v| v.is_finite()) {
            assert!(norm(sub(onboard, s.v)) < 0.5, "{s:?}: {onboard:?}");
            compared += 1;
        }
    }
    assert!(compared >= 15, "{compared}");
}

/// Writes `bytes` to a temporary file named `name`.
fn temp(name: &str, bytes: &[u8]) -> PathBuf {
    let d = std::env::temp_dir().join(format!("runtime_ulog_{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("dir");
    let p = d.join(name);
    std::fs::write(&p, bytes).expect("write");
    p
}

/// `bytes` with every `from` replaced by `to` (of the same length).
fn replaced(bytes: &[u8], from: &[u8], to: &[u8]) -> Vec<u8> {
    let mut out = bytes.to_vec();
    let mut k = 0;
    while k + from.len() <= out.len() {
        if &out[k..k + from.len()] == from {
            out[k..k + from.len()].copy_from_slice(to);
        }
        k += 1;
    }
    out
}

#[test]
fn bad_files_are_errors_naming_the_file_not_panics() {
    let real = std::fs::read(data("sample.ulg")).expect("read");
    let no_imu = replaced(&real, b"sensor_combined", b"sensor_c0mbined");
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("no_imu.ulg", no_imu, "has no `sensor_combined`"),
        ("cut.ulg", real[..2_000_000].to_vec(), "`--partial` imports"),
        (
            "garbage.ulg",
            b"\x89PNG\r\n\x1a\nnot a log at all".repeat(10),
            "not a ULog file",
        ),
        ("empty.ulg", Vec::new(), "not a ULog file"),
        (
            "header.ulg",
            real[..16].to_vec(),
            "has no `sensor_combined`",
        ),
    ];
    for (name, bytes, want) in &cases {
        let p = temp(name, bytes);
        let e = import(&p, false).expect_err(name).to_string();
        assert!(e.starts_with(&p.display().to_string()), "{name}: {e}");
        assert!(e.contains(want), "{name}: {e}");
        assert!(e.len() < 1500, "{name}: {} bytes of message", e.len());
    }
    // The topics of the log without an IMU are listed, its renamed one among them.
    let p = temp("no_imu.ulg", &cases[0].1);
    assert!(import(&p, false)
        .expect_err("no imu")
        .reason
        .contains("sensor_c0mbined"));
    let e = import(Path::new("/nonexistent/flight.ulg"), false).expect_err("missing");
    assert!(e.to_string().contains("No such file"), "{e}");
}

#[test]
fn a_log_without_an_onboard_attitude_or_a_magnetometer_imports_the_rest() {
    let real = std::fs::read(data("sample.ulg")).expect("read");
    // (file, topic or field renamed away, its new name): same lengths, so the file stays
    // a valid ULog without it.
    let cases: &[(&str, &[u8], &[u8])] = &[
        ("no_attitude.ulg", b"vehicle_attitude", b"vehicle_attitudX"),
        ("no_mag.ulg", b"magnetometer_ga", b"magnetometer_gX"),
    ];
    for (name, from, to) in cases {
        let p = temp(name, &replaced(&real, from, to));
        let i = import(&p, false).expect(name);
        assert_eq!(sensor(&i, "gyro").count, 17_070, "{name}");
        let notes = i.summary.notes.join("\n");
        if *name == "no_attitude.ulg" {
            // The field from gravity alone: the same dip, declination 0, no reference.
            assert!(i.reference.is_none() && notes.contains("no `vehicle_attitude`"));
            let f = i.field.as_ref().expect("a field");
            assert!(
                f.source.starts_with("gravity") && f.m_ned[1] == 0.0,
                "{f:?}"
            );
            let with = bench().field.as_ref().expect("field").dip_deg;
            assert!((f.dip_deg - with).abs() < 0.5, "{f:?} vs {with}");
        } else {
            assert!(i.field.is_none() && i.log.of("mag").next().is_none());
            assert!(notes.contains("no magnetometer"), "{notes}");
            assert!(!run_config(None, false).contains("m_ned ="));
        }
    }
}

#[test]
fn without_sensor_combined_the_imu_comes_from_vehicle_imu_in_si_units() {
    // The SITL log logs `vehicle_imu` too (at 2 Hz: the logger's decimation):
    // delta_angle / delta_angle_dt [rad / µs] and delta_velocity / delta_velocity_dt.
    let real = std::fs::read(data("sample_px4_events.ulg")).expect("read");
    let p = temp(
        "imu_only.ulg",
        &replaced(&real, b"sensor_combined", b"sensor_c0mbined"),
    );
    let i = import(&p, false).expect("imports from vehicle_imu");
    let g = sensor(&i, "gyro");
    assert_eq!((g.topic, g.count), ("vehicle_imu", 62), "{g:?}");
    assert!((g.rate_hz - 2.0).abs() < 0.1, "{g:?}");
    let a = rest_accel(&i);
    assert!(a[2] < -9.5 && (norm(a) - 9.81).abs() < 0.2, "{a:?}");
    let w = i.log.of("gyro").next().expect("a gyro sample").v;
    assert!(norm(w) < 0.05, "at rest: {w:?} rad/s");
}

#[test]
fn a_cut_log_imports_up_to_the_cut_with_partial_and_no_cut_panics() {
    let real = std::fs::read(data("sample.ulg")).expect("read");
    let p = temp("half.ulg", &real[..2_000_000]);
    let i = import(&p, true).expect("the first half");
    assert!(i.summary.broken.is_some());
    let n = sensor(&i, "gyro").count;
    assert!(n > 5_000 && n < 17_070, "{n}");
    assert!(i
        .summary
        .to_string()
        .contains("warning: the log ends in the middle"));
    // Cut anywhere, or with bytes overwritten in the data section: an import or an
    // error, never a panic.
    for (k, cut) in (0..real.len()).step_by(real.len() / 9).enumerate() {
        let mut bytes = real[..cut.max(1)].to_vec();
        if k % 2 == 1 {
            let at = bytes.len() * 2 / 3;
            let end = (at + 64).min(bytes.len());
            bytes[at..end].fill(0xa5);
        }
        let p = temp(&format!("cut{k}.ulg"), &bytes);
        let _ = import(&p, true);
        let _ = import(&p, false);
    }
}
