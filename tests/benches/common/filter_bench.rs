// The body of a filter benchmark, shared by `tracking.rs` and `full.rs` through
// `include!`: the including file brings `gen` (the f64 module), `gen32` (the f32 module),
// `cgen` (the f64 C filter of `generated-c`), `Filter`, `Inputs`, `Row` into scope and names
// the spec in `SPEC`. See `tracking.rs` for
// what is measured and how.

use std::hint::black_box;
use std::time::Duration;

use codegen::interp::Interpreter;
use codegen::lower::program::{self, RankOneStyle};
use codegen::lower::LoweredFilter;
use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use estimator_core::Filter as CoreFilter;
use estimator_tests::{specs, ReferenceEkf, UpdateForm};
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// The IMU period of the report [s].
const DT: f64 = 0.04;
/// Steps of synthetic flight before the benchmarked state (12 s).
const WARMUP_STEPS: usize = 300;
/// GPS fixes come once every this many IMU steps (1 Hz).
const GPS_EVERY: usize = 25;
/// The rows of one IMU period: gyro, accelerometer, magnetometer.
const IMU_ROWS: [Row; 9] = [
    Row::GyroX,
    Row::GyroY,
    Row::GyroZ,
    Row::AccelX,
    Row::AccelY,
    Row::AccelZ,
    Row::MagX,
    Row::MagY,
    Row::MagZ,
];

/// The benchmarked starting point, shared by both filters.
struct Setup {
    /// Posterior after the last warm-up step (start of the `step_40ms` benchmark).
    posterior: Filter,
    /// `posterior` after one `predict` (start of the `update/<row>` benchmarks).
    prior: Filter,
    /// The reference over the same spec, in plain form (its x and P are overwritten).
    reference: ReferenceEkf,
    /// `(measurement, row)` indices of the reference for each generated row.
    rows: [(usize, usize); gen::N_ROWS],
    /// The next step's measured value of every row.
    ys: [f64; gen::N_ROWS],
}

/// Maps every generated row to the reference's `(measurement, row)` by name.
fn row_table(reference: &ReferenceEkf) -> [(usize, usize); gen::N_ROWS] {
    let mut names = Vec::new();
    for (m, meas) in reference.model.measurements.iter().enumerate() {
        for (r, row) in meas.rows.iter().enumerate() {
            let name = if row.is_empty() {
                meas.name.clone()
            } else {
                format!("{}_{row}", meas.name)
            };
            names.push((name, (m, r)));
        }
    }
    gen::ROW_NAMES.map(|want| {
        names
            .iter()
            .find(|(name, _)| name == want)
            .unwrap_or_else(|| panic!("the reference has no row {want}"))
            .1
    })
}

/// Uniform in ±√3·σ: zero mean, variance σ².
fn noise(rng: &mut StdRng, sigma: f64) -> f64 {
    rng.random_range(-1.0..1.0) * 3f64.sqrt() * sigma
}

/// A uniformly distributed unit quaternion.
fn unit_quaternion(rng: &mut StdRng) -> [f64; 4] {
    loop {
        let v: [f64; 4] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        let n2: f64 = v.iter().map(|a| a * a).sum();
        if n2 > 1e-4 && n2 <= 1.0 {
            return v.map(|a| a / n2.sqrt());
        }
    }
}

/// Copies the generated filter's x and (unpacked) P into the reference.
fn load_reference(reference: &mut ReferenceEkf, f: &Filter) {
    reference.x = DVector::from_row_slice(&f.state.x);
    reference.p = DMatrix::from_fn(gen::N_STATES, gen::N_STATES, |i, j| f.cov.get(i, j));
}

/// The f64 filter in f32 (same layout, same parameters rounded).
fn to_f32(f: &Filter) -> gen32::Filter {
    let mut g = gen32::Filter::new();
    g.state.x = f.state.x.map(|v| v as f32);
    g.cov.p = f.cov.p.map(|v| v as f32);
    g
}

/// The measured value of every row at the truth's state, plus noise of the spec's variance.
fn measure(
    truth: &ReferenceEkf,
    rows: &[(usize, usize); gen::N_ROWS],
    rng: &mut StdRng,
) -> [f64; gen::N_ROWS] {
    let h: Vec<DVector<f64>> = (0..truth.model.measurements.len())
        .map(|m| {
            truth
                .linearize_measurement(m)
                .expect("the truth's measurements evaluate")
                .value
        })
        .collect();
    rows.map(|(m, r)| {
        let sigma = truth.model.measurements[m].variance[r].sqrt();
        h[m][r] + noise(rng, sigma)
    })
}

/// One IMU period of the generated filter: predict, then the gyro, accel and mag rows.
fn step_generated(f: &mut Filter, ys: &[f64; gen::N_ROWS]) {
    f.predict(DT, &Inputs::default());
    for row in IMU_ROWS {
        let _ = f.update_row(row, ys[row.index()], &Inputs::default());
    }
}

/// The same period through the vector updates (each sensor's rows fused together).
fn step_generated_vector(f: &mut Filter, ys: &[f64; gen::N_ROWS]) {
    f.predict(DT, &Inputs::default());
    for sensor in ["gyro", "accel", "mag"] {
        let m = gen::MEASUREMENT_NAMES
            .iter()
            .position(|&n| n == sensor)
            .expect("the spec has this sensor");
        let (first, len) = gen::MEASUREMENT_ROWS[m];
        let mut out = [Err(gen::Reject::Disabled); 3];
        let _ = f.update_measurement(
            m,
            &ys[first..first + len],
            &Inputs::default(),
            &mut out[..len],
        );
    }
}

/// The same period in f32.
fn step_generated_f32(f: &mut gen32::Filter, ys: &[f32; gen::N_ROWS]) {
    f.predict(DT as f32, &gen32::Inputs::default());
    for row in IMU_ROWS {
        let i = row.index();
        let _ = f.update_row(gen32::Row::ALL[i], ys[i], &gen32::Inputs::default());
    }
}

/// The IR interpreter of the same spec, holding `f`'s state and covariance.
fn interpreter_of(f: &Filter) -> Interpreter<f64> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(format!("../estimator-spec/specs/{SPEC}.est"));
    let spec = estimator_spec::load_file(&path).expect("the spec checks");
    let lf = LoweredFilter::new(&spec);
    let mut interp = Interpreter::new(&lf, &program::build(&lf, RankOneStyle::DEFAULT));
    CoreFilter::state_mut(&mut interp).copy_from_slice(&f.state.x);
    CoreFilter::covariance_mut(&mut interp).copy_from_slice(&f.cov.p);
    interp
}

/// The same period through the interpreter.
fn step_interpreted(f: &mut Interpreter<f64>, ys: &[f64; gen::N_ROWS]) {
    CoreFilter::predict(f, DT, &[]);
    for row in IMU_ROWS {
        let _ = CoreFilter::update_row(f, row.index(), ys[row.index()], &[]);
    }
}

/// The generated C filter of the same spec (f64, through FFI) holding `f`'s state and
/// covariance.
fn c_filter_of(f: &Filter) -> generated_c::CFilter<f64> {
    let mut c = cgen::filter();
    CoreFilter::state_mut(&mut c).copy_from_slice(&f.state.x);
    CoreFilter::covariance_mut(&mut c).copy_from_slice(&f.cov.p);
    c
}

/// The same period in the C filter: `predict` and the rows by index, as `step_generated`
/// calls them (one FFI call each, into the C `update_row` dispatcher).
fn step_c(f: &mut generated_c::CFilter<f64>, ys: &[f64; gen::N_ROWS]) {
    CoreFilter::predict(f, DT, &[]);
    for row in IMU_ROWS {
        let _ = CoreFilter::update_row(f, row.index(), ys[row.index()], &[]);
    }
}

/// The same period in the reference.
fn step_reference(r: &mut ReferenceEkf, rows: &[(usize, usize); gen::N_ROWS], ys: &[f64]) {
    let _ = r.predict(DT, &[]);
    for row in IMU_ROWS {
        let (m, k) = rows[row.index()];
        let _ = r.fuse(m, k, ys[row.index()]);
    }
}

/// Flies the generated filter for [`WARMUP_STEPS`] on a simulated truth and keeps the
/// state, the next prior and the next measured values; checks the reference agrees.
fn setup() -> Setup {
    let model = specs::load_spec(SPEC).unwrap_or_else(|d| panic!("{SPEC}.est:\n{d}"));
    let mut reference = ReferenceEkf::new(model.clone());
    reference.form = UpdateForm::Plain;
    let rows = row_table(&reference);
    let mut rng = StdRng::seed_from_u64(2024);

    // Truth: random attitude, constant rates, bias and acceleration, propagated by the
    // spec's own process model (the reference's predict; its P is irrelevant here).
    let mut truth = ReferenceEkf::new(model);
    let q = unit_quaternion(&mut rng);
    let w = [0.3, -0.2, 0.15];
    let b = [0.01, -0.02, 0.005];
    let a = [0.2, -0.1, 0.05];
    let set = |t: &mut ReferenceEkf, at: usize, v: &[f64]| {
        for (i, x) in v.iter().enumerate() {
            t.x[at + i] = *x;
        }
    };
    set(&mut truth, gen::idx::Q, &q);
    set(&mut truth, gen::idx::W, &w);
    set(&mut truth, gen::idx::B_G, &b);
    set(&mut truth, gen::idx::A, &a);

    // Estimate: the truth's attitude off by a few degrees, rates and bias unknown.
    let mut f = Filter::new();
    let mut q0 = q.map(|v| v + noise(&mut rng, 0.05));
    let n = q0.iter().map(|v| v * v).sum::<f64>().sqrt();
    q0 = q0.map(|v| v / n);
    f.state.x[gen::idx::Q..gen::idx::Q + 4].copy_from_slice(&q0);

    let fuse = |f: &mut Filter, ys: &[f64; gen::N_ROWS], step: usize| {
        for row in Row::ALL {
            if row.index() < IMU_ROWS.len() || step.is_multiple_of(GPS_EVERY) {
                let _ = f.update_row(row, ys[row.index()], &Inputs::default());
            }
        }
    };
    for step in 0..WARMUP_STEPS {
        truth.predict(DT, &[]).expect("the truth propagates");
        f.predict(DT, &Inputs::default());
        let ys = measure(&truth, &rows, &mut rng);
        fuse(&mut f, &ys, step);
    }
    truth.predict(DT, &[]).expect("the truth propagates");
    let ys = measure(&truth, &rows, &mut rng);
    let posterior = f;
    let mut prior = f;
    prior.predict(DT, &Inputs::default());

    check_agreement(&posterior, &mut reference, &rows, &ys);
    Setup {
        posterior,
        prior,
        reference,
        rows,
        ys,
    }
}

/// One full step of both filters from the same state must agree: the benchmark compares
/// two implementations of the same filter, not two filters.
fn check_agreement(
    posterior: &Filter,
    reference: &mut ReferenceEkf,
    rows: &[(usize, usize); gen::N_ROWS],
    ys: &[f64; gen::N_ROWS],
) {
    let mut f = *posterior;
    step_generated(&mut f, ys);
    load_reference(reference, posterior);
    let mut r = reference.clone();
    step_reference(&mut r, rows, ys);
    let dx = (0..gen::N_STATES)
        .map(|i| (f.state.x[i] - r.x[i]).abs())
        .fold(0.0, f64::max);
    let dp = (0..gen::N_STATES)
        .flat_map(|i| (0..gen::N_STATES).map(move |j| (i, j)))
        .map(|(i, j)| (f.cov.get(i, j) - r.p[(i, j)]).abs())
        .fold(0.0, f64::max);
    let p_scale = r.p.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
    eprintln!("agreement after one step: max |dx| = {dx:.3e}, max |dP| = {dp:.3e} (max |P| = {p_scale:.3e})");
    assert!(
        dx < 1e-9 && dp < 1e-9 * p_scale,
        "generated and reference disagree"
    );
    let mut v = *posterior;
    step_generated_vector(&mut v, ys);
    let dv = (0..gen::N_STATES)
        .map(|i| (v.state.x[i] - f.state.x[i]).abs())
        .chain(v.cov.p.iter().zip(&f.cov.p).map(|(a, b)| (a - b).abs() / p_scale))
        .fold(0.0, f64::max);
    assert!(dv < 1e-12, "the vector updates and the rows disagree: {dv:e}");
    assert!(
        r.p.clone().cholesky().is_some(),
        "the warmed-up P is not positive definite"
    );
}

/// Short runs: 0.5 s warm-up, 2 s of measurement, 20 samples per benchmark.
fn config() -> Criterion {
    Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(20)
}

fn benches(c: &mut Criterion) {
    let s = setup();
    let mut reference_prior = s.reference.clone();
    load_reference(&mut reference_prior, &s.prior);
    let mut reference_posterior = s.reference.clone();
    load_reference(&mut reference_posterior, &s.posterior);

    let mut g = c.benchmark_group("predict");
    g.bench_function("generated", |b| {
        b.iter_batched_ref(
            || s.posterior,
            |f| f.predict(black_box(DT), black_box(&Inputs::default())),
            BatchSize::SmallInput,
        )
    });
    g.bench_function("reference", |b| {
        b.iter_batched_ref(
            || reference_posterior.clone(),
            |r| r.predict(black_box(DT), black_box(&[])),
            BatchSize::SmallInput,
        )
    });
    g.finish();

    for row in Row::ALL {
        let i = row.index();
        let (m, k) = s.rows[i];
        let y = s.ys[i];
        assert!(
            { s.prior }.update_row(row, y, &Inputs::default()).is_ok()
                && reference_prior.clone().fuse(m, k, y).is_ok(),
            "row {} is not accepted",
            gen::ROW_NAMES[i]
        );
        let mut g = c.benchmark_group(format!("update/{}", gen::ROW_NAMES[i]));
        g.bench_function("generated", |b| {
            b.iter_batched_ref(
                || s.prior,
                |f| f.update_row(black_box(row), black_box(y), &Inputs::default()),
                BatchSize::SmallInput,
            )
        });
        g.bench_function("reference", |b| {
            b.iter_batched_ref(
                || reference_prior.clone(),
                |r| r.fuse(black_box(m), black_box(k), black_box(y)),
                BatchSize::SmallInput,
            )
        });
        g.finish();
    }

    let ys32 = s.ys.map(|v| v as f32);
    let posterior32 = to_f32(&s.posterior);
    let mut g = c.benchmark_group("step_40ms");
    g.bench_function("generated", |b| {
        b.iter_batched_ref(
            || s.posterior,
            |f| step_generated(f, black_box(&s.ys)),
            BatchSize::SmallInput,
        )
    });
    g.bench_function("generated_vector", |b| {
        b.iter_batched_ref(
            || s.posterior,
            |f| step_generated_vector(f, black_box(&s.ys)),
            BatchSize::SmallInput,
        )
    });
    g.bench_function("generated_f32", |b| {
        b.iter_batched_ref(
            || posterior32,
            |f| step_generated_f32(f, black_box(&ys32)),
            BatchSize::SmallInput,
        )
    });
    let interp = interpreter_of(&s.posterior);
    {
        // The interpreter computes the generated code's bits.
        let (mut a, mut b) = (s.posterior, interp.clone());
        step_generated(&mut a, &s.ys);
        step_interpreted(&mut b, &s.ys);
        assert_eq!(a.state.x.as_slice(), CoreFilter::state(&b));
        assert_eq!(a.cov.p.as_slice(), CoreFilter::covariance(&b));
    }
    g.bench_function("interpreted", |b| {
        b.iter_batched_ref(
            || interp.clone(),
            |f| step_interpreted(f, black_box(&s.ys)),
            BatchSize::SmallInput,
        )
    });
    let c = c_filter_of(&s.posterior);
    {
        // The C filter computes the generated code's bits.
        let (mut a, mut b) = (s.posterior, c.clone());
        step_generated(&mut a, &s.ys);
        step_c(&mut b, &s.ys);
        assert_eq!(a.state.x.as_slice(), CoreFilter::state(&b));
        assert_eq!(a.cov.p.as_slice(), CoreFilter::covariance(&b));
    }
    g.bench_function("generated_c", |b| {
        b.iter_batched_ref(
            || c.clone(),
            |f| step_c(f, black_box(&s.ys)),
            BatchSize::SmallInput,
        )
    });
    g.bench_function("reference", |b| {
        b.iter_batched_ref(
            || reference_posterior.clone(),
            |r| step_reference(r, &s.rows, black_box(&s.ys)),
            BatchSize::SmallInput,
        )
    });
    g.finish();
}

