//! The generated f32 tracking filter in Cortex-M4F firmware, run under QEMU, against the
//! same generated code on the host and against the f64 dense reference EKF.
//!
//! The firmware (`firmware-target/`, speed-first build) replays the 20 s sensor log of
//! `firmware-target/src/log.rs` and prints its final state and covariance diagonal as
//! IEEE-754 bits. This test includes the same `log.rs` and `replay.rs` with `#[path]`, so
//! the host runs the very same calls in the same order on the same samples.
//!
//! The error-state twin `tracking_es` (feature `error-state`, speed-first) is held the
//! same way: bit-identical to the host running `generated::f32::tracking_es` through the
//! same `replay.rs` (included a second time under [`es`]), and close to the f64 dense
//! reference with the manifold error state (`estimator_tests::manifold`).
//!
//! The same firmware with the generated C filter instead (feature `c-filter`,
//! arm-none-eabi-gcc at `-O2` and `-Os`) must end in the bits of the Rust firmware of the
//! same configuration (speed-first, size-first).
//!
//! Needs `qemu-system-arm` (and `arm-none-eabi-gcc` for the C builds) and the
//! `thumbv7em-none-eabihf` target: skipped with a message when missing on a developer
//! machine, failed when `CI` is set.

mod firmware;

#[path = "../../firmware-target/src/log.rs"]
#[allow(dead_code)]
mod log;
/// The additive filter of the firmware's default build, as `replay.rs` calls it.
use generated::f32::tracking as filter;
#[path = "../../firmware-target/src/replay.rs"]
#[allow(dead_code)]
#[allow(clippy::duplicate_mod)] // on purpose: the same replay over two filters (see `es`)
mod replay;

/// The error-state twin of the firmware's feature `error-state`, through the same replay.
#[path = "firmware/es_replay.rs"]
mod es;

use std::sync::OnceLock;

use estimator_tests::{specs, ReferenceEkf, Reject, UpdateForm};
use filter::Filter;
use firmware::qemu::Output;
use firmware::Config;

/// The firmware's report in `config`, built and run once per configuration for all tests
/// of this file (`None`: skipped).
fn run_once(cell: &'static OnceLock<Option<Output>>, config: Config) -> Option<&'static Output> {
    cell.get_or_init(|| {
        let qemu = firmware::require_tool("qemu-system-arm")?;
        let elf = firmware::build(config);
        Some(Output::parse(&firmware::qemu::run(&qemu, &elf)))
    })
    .as_ref()
}

/// The additive filter's speed-first firmware.
fn firmware_output() -> Option<&'static Output> {
    static OUT: OnceLock<Option<Output>> = OnceLock::new();
    run_once(&OUT, Config::Speed)
}

/// The error-state filter's speed-first firmware.
fn es_firmware_output() -> Option<&'static Output> {
    static OUT: OnceLock<Option<Output>> = OnceLock::new();
    run_once(&OUT, Config::EsSpeed)
}

/// The firmware in the other configurations: the C filter (feature `c-filter`) at `-O2`
/// and at `-Os`, and the Rust size-first build the latter is compared with (`None`:
/// skipped, QEMU or arm-none-eabi-gcc missing on a developer machine).
fn other_firmware_outputs() -> Option<&'static [(firmware::Config, Output)]> {
    static OUT: OnceLock<Option<Vec<(firmware::Config, Output)>>> = OnceLock::new();
    OUT.get_or_init(|| {
        let qemu = firmware::require_tool("qemu-system-arm")?;
        firmware::require_tool("arm-none-eabi-gcc")?;
        let configs = [
            firmware::Config::CSpeed,
            firmware::Config::Size,
            firmware::Config::CSize,
        ];
        Some(
            configs
                .into_iter()
                .map(|c| {
                    (
                        c,
                        Output::parse(&firmware::qemu::run(&qemu, &firmware::build(c))),
                    )
                })
                .collect(),
        )
    })
    .as_deref()
}

/// What a host replay ended with, in the firmware report's terms (the two filters' replay
/// modules have distinct types).
struct HostRun {
    x: Vec<f32>,
    /// The covariance diagonal; NaN where P has no entry (an error-state quaternion's
    /// `q_0`), as the firmware prints it.
    pdiag: Vec<f32>,
    steps: u32,
    mag_steps: u32,
    gps_steps: u32,
    accepted: u32,
    rejected: [u32; 5],
    filter_bytes: usize,
}

/// Replays the log on the host through `$m::replay` with the filter `$m::filter`.
macro_rules! host_run {
    ($($m:ident)::+) => {{
        use $($m)::+::filter::{Covariance, Filter, N_STATES};
        use $($m)::+::replay;
        let mut f = Filter::new();
        let r = replay::replay(&mut f, &log::LOG, &mut replay::NoClock);
        let pdiag = (0..N_STATES)
            .map(|i| Covariance::slot(i, i).and_then(|k| f.cov.p.get(k)).copied())
            .map(|p| p.unwrap_or(f32::NAN))
            .collect();
        HostRun {
            x: f.state.x.to_vec(),
            pdiag,
            steps: r.steps,
            mag_steps: r.mag_steps,
            gps_steps: r.gps_steps,
            accepted: r.accepted,
            rejected: r.rejected,
            filter_bytes: std::mem::size_of::<Filter>(),
        }
    }};
}

/// The host run of the additive filter's generated f32 code on the same log.
fn host_run() -> HostRun {
    host_run!(self)
}

/// The host run of the error-state filter's generated f32 code on the same log.
fn es_host_run() -> HostRun {
    host_run!(es)
}

/// Distance in units in the last place: the number of f32 values between `a` and `b`; 0
/// for two NaN of the same bits (a diagonal entry P does not have, on both sides).
fn ulps(a: f32, b: f32) -> u64 {
    if a.is_nan() && a.to_bits() == b.to_bits() {
        return 0;
    }
    assert!(!a.is_nan() && !b.is_nan(), "NaN: {a} vs {b}");
    let ordered = |x: f32| {
        let b = x.to_bits();
        if b & 0x8000_0000 != 0 {
            -i64::from(b & 0x7fff_ffff)
        } else {
            i64::from(b)
        }
    };
    ordered(a).abs_diff(ordered(b))
}

/// Largest difference allowed between the additive filter's firmware and the host, per
/// value.
///
/// Both run the same instruction sequence of IEEE-754 binary32 operations: rustc never
/// contracts `a * b + c` into a fused multiply-add (on either target) and the Cortex-M4F
/// FPU runs with its reset FPSCR (round to nearest, no flush-to-zero, no default NaN);
/// `+ − × ÷` and `sqrt` are correctly rounded on both (libm's `sqrtf`: software on the
/// M4F, SSE on x86-64). So the results are expected bit-identical. A few ULP of slack
/// covers a libm function that is not correctly rounded and has an architecture-specific
/// version (none is used by this spec today); anything more is a real divergence.
const MAX_ULPS: u64 = 4;

/// The error-state filter must match the host bit for bit: the same argument as
/// [`MAX_ULPS`], and its generated code calls no libm function but `sqrtf` (the
/// renormalisation after each reset), which is correctly rounded on both targets.
const ES_MAX_ULPS: u64 = 0;

/// One filter the firmware embeds: its firmware run, its host run of the same generated
/// f32 code through the same replay, its spec (for the f64 reference) and how far the
/// firmware may be from the host.
struct Variant {
    name: &'static str,
    firmware: fn() -> Option<&'static Output>,
    host: fn() -> HostRun,
    spec: &'static str,
    max_ulps: u64,
}

const VARIANTS: [Variant; 2] = [
    Variant {
        name: "tracking (speed)",
        firmware: firmware_output,
        host: host_run,
        spec: "tracking",
        max_ulps: MAX_ULPS,
    },
    Variant {
        name: "tracking_es (es-speed)",
        firmware: es_firmware_output,
        host: es_host_run,
        spec: "tracking_es",
        max_ulps: ES_MAX_ULPS,
    },
];

#[test]
fn firmware_output_is_the_host_output_within_a_few_ulps() {
    for v in &VARIANTS {
        let Some(fw) = (v.firmware)() else { return };
        let host = (v.host)();
        let name = v.name;
        assert_eq!(fw.steps, u64::from(host.steps), "{name}");
        assert_eq!(fw.mag_steps, u64::from(host.mag_steps), "{name}");
        assert_eq!(fw.gps_steps, u64::from(host.gps_steps), "{name}");
        assert_eq!(fw.accepted, u64::from(host.accepted), "{name}");
        assert_eq!(fw.rejected, host.rejected.map(u64::from), "{name}");
        assert_eq!(
            fw.filter_bytes, host.filter_bytes as u64,
            "{name}: filter RAM"
        );
        let mut worst = 0;
        for (what, fw_v, host_v) in [
            ("x", &fw.x, &host.x),
            ("P diagonal", &fw.pdiag, &host.pdiag),
        ] {
            assert_eq!(fw_v.len(), host_v.len(), "{name}: {what} length");
            for (i, (&a, &b)) in fw_v.iter().zip(host_v.iter()).enumerate() {
                let d = ulps(a, b);
                assert!(
                    d <= v.max_ulps,
                    "{name}: {what}[{i}]: firmware {a:e} vs host {b:e} ({d} ULP)"
                );
                worst = worst.max(d);
            }
        }
        eprintln!(
            "{name}: firmware vs host: largest difference {worst} ULP over {} values",
            fw.x.len() + fw.pdiag.len()
        );
    }
}

/// Every firmware replays the whole log; the additive filter accepts every row, the
/// error-state filter rejects only rows its 5σ innovation gate or its health check rejects
/// (how many: the same as the f64 reference, held by
/// `firmware_output_is_close_to_the_f64_reference`), never a non-finite, disabled or
/// out-of-range one.
#[test]
fn firmware_replays_the_whole_log_rejecting_only_gated_or_unhealthy_rows() {
    for v in &VARIANTS {
        let Some(fw) = (v.firmware)() else { return };
        let name = v.name;
        assert_eq!(fw.steps, log::TICKS as u64, "{name}");
        // 20 s at one sample per 140 ± 5 ms: between 20/0.145 and 20/0.135 samples.
        assert!(
            (137..=149).contains(&fw.mag_steps),
            "{name}: mag steps {}",
            fw.mag_steps
        );
        assert_eq!(fw.gps_steps, (log::TICKS / log::GPS_EVERY) as u64, "{name}");
        let rejected: u64 = fw.rejected.iter().sum();
        assert_eq!(
            fw.accepted + rejected,
            6 * fw.steps + 3 * fw.mag_steps + 6 * fw.gps_steps,
            "{name}"
        );
        let [non_finite, _, _, disabled, out_of_range] = fw.rejected;
        assert_eq!(
            [non_finite, disabled, out_of_range],
            [0; 3],
            "{name}: the log is finite and every row enabled"
        );
    }
    let fw = firmware_output().expect("built above");
    assert_eq!(
        fw.rejected, [0; 5],
        "tracking: nothing is gated and the log is finite and plausible"
    );
    assert_eq!(fw.filter_bytes, std::mem::size_of::<Filter>() as u64);
}

/// `f32 − f64` of the final state, as a fraction of the reference's standard deviation.
const STATE_SIGMAS: f64 = 0.01;
/// Relative difference of the final variances.
const VARIANCE_REL: f64 = 0.01;

/// Firmware (f32) against the dense reference EKF (f64, Plain covariance form like the
/// generated code, same log, same order, same rejection rules), for each filter: the
/// additive `tracking` and the error-state `tracking_es` (the reference's manifold error
/// state, `estimator_tests::manifold`: numerical Jacobians through the exponential map,
/// a vector update's rows fused and P reset once after them, `with_deferred_reset`, as the
/// generated vector updates do). Measured: 1.3e-4 σ and 5e-5 relative for `tracking`,
/// 1.5e-4 σ and 5e-5 for `tracking_es`, whose same two rows are gated on both sides.
///
/// Tolerances: each state may differ by 1% of the reference's own posterior standard
/// deviation, and each variance by 1%. Rounding in f32 (unit roundoff 6e-8) perturbs
/// every update slightly; a stable filter does not accumulate such perturbations but
/// forgets them at the rate it forgets its initial condition, so the end-of-run difference
/// should stay orders of magnitude below what the filter itself claims as its uncertainty
/// — 1% of σ is far below anything a user of the estimate could notice, and a wrong
/// Jacobian entry or a mis-ordered update shows up as a difference of order σ. An
/// error-state quaternion is compared by its rotation error `Log(conj(q_ref) ⊗ q_fw)`
/// against the δθ σ on its tangent indices; its `q_0` index has no variance (the
/// firmware prints NaN, the reference holds 0).
#[test]
fn firmware_output_is_close_to_the_f64_reference() {
    for v in &VARIANTS {
        let Some(fw) = (v.firmware)() else { return };
        let run = reference_replay(v.spec);
        let rows = &run.rows;
        assert_eq!(
            (fw.accepted, fw.rejected[1], fw.rejected[2]),
            (rows.accepted, rows.unhealthy, rows.gated),
            "{}: rows accepted, rejected by the health check, gated",
            v.name
        );
        let ekf = &run.ekf;
        let blocks = estimator_tests::manifold::error_blocks(&ekf.model);
        let x_ref: Vec<f64> = ekf.x.iter().copied().collect();
        let x_fw: Vec<f64> = fw.x.iter().map(|&a| f64::from(a)).collect();
        let dx = state_difference(&x_fw, &x_ref, &blocks);
        let mut worst_sigmas: f64 = 0.0;
        let mut worst_rel: f64 = 0.0;
        for (i, dx) in dx.iter().enumerate() {
            let var = ekf.p[(i, i)];
            if blocks.contains(&i) {
                assert!(fw.pdiag[i].is_nan() && var == 0.0, "{}: P[{i},{i}]", v.name);
                continue;
            }
            let sigma = var.sqrt();
            assert!(
                dx.abs() <= STATE_SIGMAS * sigma,
                "{}: x[{i}]: firmware − reference {dx:e} (σ {sigma:e})",
                v.name
            );
            let rel = (f64::from(fw.pdiag[i]) - var).abs() / var;
            assert!(
                rel <= VARIANCE_REL,
                "{}: P[{i},{i}]: firmware {} vs reference {var} ({rel:e} relative)",
                v.name,
                fw.pdiag[i],
            );
            worst_sigmas = worst_sigmas.max(dx.abs() / sigma);
            worst_rel = worst_rel.max(rel);
        }
        eprintln!(
            "{}: firmware vs f64 reference: largest state difference {worst_sigmas:.2e} σ, \
             largest variance difference {worst_rel:.2e} relative",
            v.name
        );
    }
}

/// How the reference's rows ended.
#[derive(Debug, Default)]
struct RowCounts {
    accepted: u64,
    /// Rejected by the health check (the firmware's "non-positive variance" count).
    unhealthy: u64,
    gated: u64,
}

/// The reference after the whole log, with its row counts.
struct ReferenceRun {
    ekf: ReferenceEkf,
    rows: RowCounts,
}

/// The f64 reference EKF of `spec` run over the log in the replay's order: predict, gyro
/// and accelerometer rows, the magnetometer's when due, the GPS's when due; each
/// measurement's rows as one vector update (an error-state reset once, after its rows).
fn reference_replay(spec: &str) -> ReferenceRun {
    let model = specs::load_spec(spec).unwrap_or_else(|d| panic!("{spec}.est:\n{d}"));
    let mut ekf = ReferenceEkf::new(model);
    ekf.form = UpdateForm::Plain;
    let index = |ekf: &ReferenceEkf, name: &str| {
        ekf.measurement_index(name)
            .unwrap_or_else(|| panic!("no measurement {name}"))
    };
    let [gyro, accel, mag, gps_pos, gps_vel] =
        ["gyro", "accel", "mag", "gps_pos", "gps_vel"].map(|n| index(&ekf, n));
    let mut rows = RowCounts::default();
    for s in &log::LOG {
        ekf.predict(f64::from(log::TE), &[])
            .expect("predict evaluates");
        let mut fused = vec![(gyro, s.gyro), (accel, s.accel)];
        if s.mag_due {
            fused.push((mag, s.mag));
        }
        if s.gps_due {
            fused.extend([(gps_pos, s.gps_pos), (gps_vel, s.gps_vel)]);
        }
        for (meas, ys) in fused {
            ekf.with_deferred_reset(|ekf| {
                for (row, y) in ys.iter().enumerate() {
                    match ekf.fuse(meas, row, f64::from(*y)) {
                        Ok(_) => rows.accepted += 1,
                        Err(Reject::Gated { .. }) => rows.gated += 1,
                        Err(Reject::NegativeVariance) => rows.unhealthy += 1,
                        Err(e) => panic!("{spec}: measurement {meas} row {row}: {e:?}"),
                    }
                }
            });
        }
    }
    ReferenceRun { ekf, rows }
}

/// `a ⊟ b` per state index: the difference, except on an error-state quaternion block at
/// offset `o` (of `blocks`), whose tangent indices `o+1..o+4` get the rotation error
/// `2 v / w` of `conj(q_b) ⊗ q_a` (v its vector part, w its scalar) and index `o` zero.
fn state_difference(a: &[f64], b: &[f64], blocks: &[usize]) -> Vec<f64> {
    let mut d: Vec<f64> = a.iter().zip(b).map(|(a, b)| a - b).collect();
    for &o in blocks {
        let (qa, qb) = (&a[o..o + 4], &b[o..o + 4]);
        let w = qb[0] * qa[0] + qb[1] * qa[1] + qb[2] * qa[2] + qb[3] * qa[3];
        let (va, vb) = ([qa[1], qa[2], qa[3]], [qb[1], qb[2], qb[3]]);
        let cross = [
            vb[1] * va[2] - vb[2] * va[1],
            vb[2] * va[0] - vb[0] * va[2],
            vb[0] * va[1] - vb[1] * va[0],
        ];
        d[o] = 0.0;
        for l in 0..3 {
            let v = qb[0] * va[l] - qa[0] * vb[l] - cross[l];
            d[o + 1 + l] = 2.0 * v / w;
        }
    }
    d
}

/// A sanity check of the log (not of the filter's accuracy): by the end, at rest after
/// eight turns, the estimate is within a few degrees of the true attitude and near the
/// true gyro bias. The turns are hard for a 25 Hz Euler-discretised model (up to 0.24 rad
/// per step), so the bounds are loose; a wrong sign or axis in the log gives tens of
/// degrees.
#[test]
fn the_replayed_filter_tracks_the_true_attitude_and_gyro_bias() {
    for v in &VARIANTS {
        tracks_the_true_attitude_and_gyro_bias(v.name, &(v.host)());
    }
}

fn tracks_the_true_attitude_and_gyro_bias(name: &str, host: &HostRun) {
    let q = &host.x[9..13];
    let truth = log::LOG[log::TICKS - 1].q_true;
    let dot: f32 = q.iter().zip(truth.iter()).map(|(a, b)| a * b).sum();
    let angle_deg = 2.0 * dot.abs().min(1.0).acos().to_degrees();
    let bias = &host.x[16..19];
    let bias_err = bias
        .iter()
        .zip(log::GYRO_BIAS.iter())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    eprintln!("{name}: final attitude error {angle_deg:.3}°, gyro bias error {bias_err:e} rad/s");
    assert!(angle_deg < 5.0, "{name}: attitude error {angle_deg}°");
    assert!(bias_err < 0.01, "{name}: gyro bias error {bias_err} rad/s");
}

/// The log's own consistency: unit true quaternions, the accelerometer seeing gravity
/// (|a| ≈ g0) and the magnetometer the unit field, within the noise.
#[test]
fn the_log_is_consistent_with_the_sensor_models() {
    let norm = |v: &[f32]| v.iter().map(|a| a * a).sum::<f32>().sqrt();
    for (k, s) in log::LOG.iter().enumerate() {
        assert!(
            (norm(&s.q_true) - 1.0).abs() < 1e-5,
            "tick {k}: |q| {}",
            norm(&s.q_true)
        );
        // Noise σ per axis: 0.1 m/s² and 0.032; 6σ·√3 bounds the norm error.
        assert!(
            (norm(&s.accel) - log::G0).abs() < 1.1,
            "tick {k}: |a| {}",
            norm(&s.accel)
        );
        assert!(
            (norm(&s.mag) - 1.0).abs() < 0.33,
            "tick {k}: |m| {}",
            norm(&s.mag)
        );
    }
    let (s, c) = log::sin_cos(1.0);
    assert!((s - 1f32.sin()).abs() < 1e-6 && (c - 1f32.cos()).abs() < 1e-6);
    let (s, c) = log::sin_cos(3.0);
    assert!((s - 3f32.sin()).abs() < 1e-6 && (c - 3f32.cos()).abs() < 1e-6);
}

/// The generated C filter, compiled by arm-none-eabi-gcc into the same firmware, ends in
/// the Rust firmware's bits: at `-O2` (fused vector updates) those of the speed-first
/// build, at `-Os` (looped correction, the vector updates calling the rows) those of the
/// size-first build — 0 ULP on the 19 states and the 19 variances, the same rows accepted
/// and rejected, the same struct size on both sides of the FFI. (The two builds differ
/// from each other: fused rows round differently from rows in turn.)
#[test]
fn c_firmware_output_is_the_rust_firmware_output_bit_for_bit() {
    let (Some(speed), Some(others)) = (firmware_output(), other_firmware_outputs()) else {
        return;
    };
    let output = |config| {
        others
            .iter()
            .find(|(c, _)| *c == config)
            .map(|(_, o)| o)
            .expect("built")
    };
    let pairs = [
        (firmware::Config::CSpeed, speed, "-O2"),
        (
            firmware::Config::CSize,
            output(firmware::Config::Size),
            "-Os",
        ),
    ];
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for (config, rust, expected_opt) in pairs {
        let c = output(config);
        let what = config.key();
        let (opt, size) = c
            .c_filter
            .clone()
            .expect("the C build reports its C filter");
        assert_eq!(opt, expected_opt, "{what}");
        assert_eq!(
            size, c.filter_bytes,
            "{what}: sizeof(tracking_filter) vs the Rust mirror"
        );
        assert_eq!(c.filter_bytes, rust.filter_bytes, "{what}: filter RAM");
        assert_eq!(c.accepted, rust.accepted, "{what}");
        assert_eq!(c.rejected, rust.rejected, "{what}");
        assert_eq!(bits(&c.x), bits(&rust.x), "{what}: state");
        assert_eq!(bits(&c.pdiag), bits(&rust.pdiag), "{what}: P diagonal");
        eprintln!("{what} ({opt}): 38 values bit-identical to the Rust firmware");
    }
}
