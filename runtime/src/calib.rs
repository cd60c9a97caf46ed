//! Sphere-fit calibration (the report's CALIBRATE, SPHEREMAG, SPHEREACC; MODEL.md §2.3.3):
//! non-linear least squares by Levenberg–Marquardt (`levenberg-marquardt` over nalgebra).
//!
//! - Magnetometer: readings taken through all attitudes lie on a sphere; [`fit_mag`] finds
//!   the centre `c` (the bias) and radius `ρ` minimising `Σ (‖m_k − c‖ − ρ)²`.
//! - Accelerometer: readings at rest (or rotating about the sensor) lie on an ellipsoid;
//!   [`fit_accel`] finds the diagonal gains `K` and bias `β` minimising
//!   `Σ (‖K⁻¹ (a_k − β)‖ − g0)²`.
//! - Dip angle: [`dip_angle`] from joint gravity and field readings,
//!   `cos θ = g·m / (|g||m|)`, θ measured from the vertical (down), dip = 90° − θ.
//! - Coverage: [`spread`], how far the readings' directions about the fitted centre
//!   reach round the sphere (the square root of the smallest eigenvalue of their
//!   covariance: 0.577 for the whole sphere, 0.289 for a hemisphere, 0.027 for a cap of
//!   ±25°). Below [`MIN_SPREAD`] the fit is not to be trusted, whatever its residuals and
//!   standard errors say: a sphere through a small cap trades its radius against its
//!   centre along the cap's axis, and the residuals of a wrong sphere stay small.

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt, TerminationReason};
use nalgebra::{storage::Owned, DMatrix, DVector, Dyn};

use crate::filter::DynFilter;
use crate::log::SensorLog;
use crate::math::{dot, norm, sub, V3};
use crate::run::Values;
use crate::text::{num, sig};

/// A magnetometer sphere: `m = ρ u + c` for unit `u`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MagFit {
    /// Centre (the hard-iron bias), sensor units.
    pub centre: V3,
    /// Radius (the field norm), sensor units.
    pub radius: f64,
    /// Standard errors of the centre and the radius (from `(JᵀJ)⁻¹` scaled by the
    /// residual variance).
    pub centre_se: V3,
    pub radius_se: f64,
    /// RMS of the residuals `‖m_k − c‖ − ρ`.
    pub rms: f64,
    /// Number of readings.
    pub samples: usize,
    /// How far the readings reach round the sphere ([`spread`]).
    pub spread: f64,
}

/// An accelerometer ellipsoid: `a = K f + β` with `‖f‖ = g0` at rest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AccelFit {
    /// Diagonal gains `K`.
    pub gain: V3,
    /// Bias `β` [m/s²].
    pub bias: V3,
    /// Standard errors of the gains and the bias.
    pub gain_se: V3,
    pub bias_se: V3,
    /// RMS of the residuals `‖K⁻¹ (a_k − β)‖ − g0` [m/s²].
    pub rms: f64,
    pub samples: usize,
    /// How far the readings reach round the sphere ([`spread`]).
    pub spread: f64,
}

impl AccelFit {
    /// `S_a = K` as the row-major 3×3 the generated `Params` hold.
    pub fn s_a(&self) -> [f64; 9] {
        let k = self.gain;
        [k[0], 0.0, 0.0, 0.0, k[1], 0.0, 0.0, 0.0, k[2]]
    }

    /// The run-config parameters that give `f` this calibration: `S_a` (or the gains
    /// `K_a`, for filters that estimate the misalignments) and `beta_a`, those of them
    /// that `f` has.
    pub fn params_for(&self, f: &dyn DynFilter) -> Vec<(String, Values)> {
        let mut out = Vec::new();
        if f.param("S_a").is_some() {
            out.push(("S_a".to_owned(), Values::Many(self.s_a().to_vec())));
        } else if f.param("K_a").is_some() {
            out.push(("K_a".to_owned(), Values::Many(self.gain.to_vec())));
        }
        if f.param("beta_a").is_some() {
            out.push(("beta_a".to_owned(), Values::Many(self.bias.to_vec())));
        }
        out
    }
}

/// Which sphere a problem fits.
#[derive(Clone, Copy)]
enum Kind {
    /// Parameters `c (3), ρ`.
    Mag,
    /// Parameters `K (3), β (3)`, with the target norm `g0`.
    Accel { g0: f64 },
}

struct Sphere<'a> {
    kind: Kind,
    data: &'a [V3],
    p: DVector<f64>,
}

impl Sphere<'_> {
    /// Residual and its gradient for one reading.
    fn row(&self, m: V3) -> (f64, [f64; 6]) {
        let p = &self.p;
        let mut grad = [0.0; 6];
        match self.kind {
            Kind::Mag => {
                let d = sub(m, [p[0], p[1], p[2]]);
                let n = norm(d).max(f64::MIN_POSITIVE);
                for i in 0..3 {
                    grad[i] = -d[i] / n;
                }
                grad[3] = -1.0;
                (n - p[3], grad)
            }
            Kind::Accel { g0 } => {
                let mut u = [0.0; 3];
                for i in 0..3 {
                    u[i] = (m[i] - p[3 + i]) / p[i];
                }
                let n = norm(u).max(f64::MIN_POSITIVE);
                for i in 0..3 {
                    grad[i] = -u[i] * u[i] / (n * p[i]);
                    grad[3 + i] = -u[i] / (n * p[i]);
                }
                (n - g0, grad)
            }
        }
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Sphere<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.p.copy_from(x);
    }

    fn params(&self) -> DVector<f64> {
        self.p.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        let r = DVector::from_iterator(self.data.len(), self.data.iter().map(|&m| self.row(m).0));
        r.iter().all(|v| v.is_finite()).then_some(r)
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let n = self.p.len();
        let mut j = DMatrix::zeros(self.data.len(), n);
        for (k, &m) in self.data.iter().enumerate() {
            let (_, g) = self.row(m);
            for (i, v) in g.iter().take(n).enumerate() {
                j[(k, i)] = *v;
            }
        }
        j.iter().all(|v| v.is_finite()).then_some(j)
    }
}

/// What a fit on readings from too few attitudes needs.
const COVERAGE: &str = "the log does not cover enough attitudes (rotate the sensor through \
                        all orientations, about itself, while logging)";

/// A magnetometer fit whose residual RMS is above this fraction of the radius found no
/// sphere (readings through all attitudes with 3 % noise give 0.03).
const MAX_RELATIVE_RMS: f64 = 0.2;

/// Accelerometer gains outside this range, or known worse than [`MAX_GAIN_SE`], are not a
/// calibration (MEMS scale errors are a few per cent) but a fit on too few attitudes.
const GAIN_RANGE: std::ops::RangeInclusive<f64> = 0.5..=2.0;
const MAX_GAIN_SE: f64 = 0.05;

/// A solver failure in the user's terms.
fn failure(t: &TerminationReason) -> String {
    let why = match t {
        TerminationReason::LostPatience | TerminationReason::NoImprovementPossible(_) => COVERAGE,
        TerminationReason::Numerical(_) | TerminationReason::User(_) => {
            "a reading made the sphere non-finite (an outlier, or readings of very \
             different scales)"
        }
        _ => "the readings do not determine a sphere",
    };
    format!("the fit did not converge: {why}")
}

/// A fit's parameters, their standard errors and the residual RMS.
struct Solution {
    p: DVector<f64>,
    se: Vec<f64>,
    rms: f64,
}

/// Runs Levenberg–Marquardt from `start`.
fn solve(kind: Kind, data: &[V3], start: Vec<f64>) -> Result<Solution, String> {
    let need = start.len() + 1;
    if data.len() < need {
        return Err(format!(
            "{} readings: a sphere fit needs at least {need}, through all attitudes",
            data.len()
        ));
    }
    if data.iter().any(|m| m.iter().any(|v| !v.is_finite())) {
        return Err("a reading has a missing (NaN) or infinite axis".into());
    }
    let problem = Sphere {
        kind,
        data,
        p: DVector::from_vec(start),
    };
    let (problem, report) = LevenbergMarquardt::new().minimize(problem);
    if !report.termination.was_successful() {
        return Err(failure(&report.termination));
    }
    let r = problem.residuals().ok_or(
        "the fit ended on a non-finite residual: the readings are too far from a sphere \
         (an outlier, or values of very different scales)",
    )?;
    let n = problem.p.len();
    let dof = (data.len() - n) as f64;
    let sigma2 = r.norm_squared() / dof;
    let jtj = problem
        .jacobian()
        .map(|j| j.tr_mul(&j))
        .ok_or("the fit ended on a non-finite Jacobian")?;
    let cov = jtj
        .try_inverse()
        .ok_or_else(|| format!("the readings do not determine the sphere: {COVERAGE}"))?;
    let se = (0..n)
        .map(|i| (cov[(i, i)] * sigma2).max(0.0).sqrt())
        .collect();
    let rms = (r.norm_squared() / data.len() as f64).sqrt();
    Ok(Solution {
        p: problem.p,
        se,
        rms,
    })
}

/// Per-axis `(min + max)/2` and `(max − min)/2`: the starting centre and semi-axes.
fn extent(data: &[V3]) -> (V3, V3) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for m in data {
        for i in 0..3 {
            lo[i] = lo[i].min(m[i]);
            hi[i] = hi[i].max(m[i]);
        }
    }
    let mut c = [0.0; 3];
    let mut h = [0.0; 3];
    for i in 0..3 {
        c[i] = (lo[i] + hi[i]) / 2.0;
        h[i] = (hi[i] - lo[i]) / 2.0;
    }
    (c, h)
}

/// Fits the magnetometer sphere to `readings`.
pub fn fit_mag(readings: &[V3]) -> Result<MagFit, String> {
    let (c, h) = extent(readings);
    let rho = (h[0] + h[1] + h[2]) / 3.0;
    let Solution { p, se, rms } = solve(Kind::Mag, readings, vec![c[0], c[1], c[2], rho])?;
    let radius = p[3].abs();
    // Written so that a NaN RMS or radius is refused too.
    let on_sphere = rms <= MAX_RELATIVE_RMS * radius;
    if !on_sphere {
        return Err(format!(
            "the fit found no sphere (residual RMS {} is over {:.0} % of the radius {}): \
             {COVERAGE}",
            num(rms),
            MAX_RELATIVE_RMS * 100.0,
            num(radius)
        ));
    }
    Ok(MagFit {
        centre: [p[0], p[1], p[2]],
        radius,
        centre_se: [se[0], se[1], se[2]],
        radius_se: se[3],
        rms,
        samples: readings.len(),
        spread: spread(readings, [p[0], p[1], p[2]], [1.0; 3]),
    })
}

/// Below this [`spread`] a sphere fit is not trustworthy: the readings cover less of
/// the sphere than a hemisphere (0.289) does.
pub const MIN_SPREAD: f64 = 0.2;

/// The spread of the directions of `readings` about `centre` (each axis divided by
/// `gain`): `√λ_min` of the covariance of the unit vectors `(m_k − c)/K`, normalised.
/// Readings all over the sphere give `1/√3 ≈ 0.577`, a hemisphere `1/√12 ≈ 0.289`, a cap
/// of half-angle α `(1 − cos α)/√12`; 0 for fewer than two directions.
pub fn spread(readings: &[V3], centre: V3, gain: V3) -> f64 {
    let units: Vec<V3> = readings
        .iter()
        .map(|m| [0, 1, 2].map(|i| (m[i] - centre[i]) / gain[i]))
        .filter(|d| norm(*d) > 0.0 && d.iter().all(|v| v.is_finite()))
        .map(crate::math::unit)
        .collect();
    if units.len() < 2 {
        return 0.0;
    }
    let n = units.len() as f64;
    let mean = units.iter().fold([0.0; 3], |s, u| {
        crate::math::add(s, crate::math::scale(*u, 1.0 / n))
    });
    let mut cov = nalgebra::Matrix3::<f64>::zeros();
    for u in &units {
        let d = nalgebra::Vector3::from(sub(*u, mean));
        cov += d * d.transpose() / n;
    }
    let smallest = cov.symmetric_eigenvalues().min();
    smallest.max(0.0).sqrt()
}

/// Fits the accelerometer gains and bias to `readings` taken at rest (or rotating about
/// the sensor: no translation), with gravity `g0`.
pub fn fit_accel(readings: &[V3], g0: f64) -> Result<AccelFit, String> {
    if !(g0 > 0.0 && g0.is_finite()) {
        return Err(format!("g0 = {g0} must be positive"));
    }
    let (c, h) = extent(readings);
    let k = |i: usize| if h[i] > 0.0 { h[i] / g0 } else { 1.0 };
    let start = vec![k(0), k(1), k(2), c[0], c[1], c[2]];
    let Solution { p, se, rms } = solve(Kind::Accel { g0 }, readings, start)?;
    let plausible = (0..3).all(|i| GAIN_RANGE.contains(&p[i]) && se[i] <= MAX_GAIN_SE);
    if !plausible {
        return Err(format!(
            "the fit did not converge to plausible gains (K = [{}] ± [{}], expected within \
             {}–{} ± {MAX_GAIN_SE}): {COVERAGE}",
            (0..3).map(|i| sig(p[i], 4)).collect::<Vec<_>>().join(", "),
            se.iter()
                .take(3)
                .map(|v| sig(*v, 2))
                .collect::<Vec<_>>()
                .join(", "),
            GAIN_RANGE.start(),
            GAIN_RANGE.end()
        ));
    }
    Ok(AccelFit {
        gain: [p[0], p[1], p[2]],
        bias: [p[3], p[4], p[5]],
        gain_se: [se[0], se[1], se[2]],
        bias_se: [se[3], se[4], se[5]],
        rms,
        samples: readings.len(),
        spread: spread(readings, [p[3], p[4], p[5]], [p[0], p[1], p[2]]),
    })
}

/// The readings of one sensor of a log.
pub fn readings(log: &SensorLog, sensor: &str) -> Vec<V3> {
    log.of(sensor).map(|s| s.v).collect()
}

/// The dip angle [rad] below the horizon from joint readings: each magnetometer reading
/// (minus `mag_centre`) with the accelerometer reading nearest in time (within
/// `max_dt` seconds; gains `K` and bias `β` removed). At rest the accelerometer measures
/// `−g` in body axes, so gravity is `g = −a`. Returns the mean of `90° − θ` with
/// `cos θ = g·m / (|g||m|)`, and the number of pairs.
pub fn dip_angle(
    log: &SensorLog,
    accel: &AccelFit,
    mag_centre: V3,
    max_dt: f64,
) -> Result<(f64, usize), String> {
    let acc: Vec<(f64, V3)> = log.of("accel").map(|s| (s.t, s.v)).collect();
    let mut sum = 0.0;
    let mut n = 0usize;
    for m in log.of("mag") {
        let k = acc.partition_point(|(t, _)| *t < m.t);
        let best = [k.checked_sub(1), Some(k)]
            .into_iter()
            .flatten()
            .filter_map(|i| acc.get(i))
            .min_by(|a, b| (a.0 - m.t).abs().total_cmp(&(b.0 - m.t).abs()));
        let Some(&(ta, a)) = best else { continue };
        if (ta - m.t).abs() > max_dt {
            continue;
        }
        let mut g = [0.0; 3];
        for i in 0..3 {
            g[i] = -(a[i] - accel.bias[i]) / accel.gain[i];
        }
        let b = sub(m.v, mag_centre);
        let d = norm(g) * norm(b);
        if !(d > 0.0 && d.is_finite()) {
            continue;
        }
        let theta = (dot(g, b) / d).clamp(-1.0, 1.0).acos();
        sum += std::f64::consts::FRAC_PI_2 - theta;
        n += 1;
    }
    if n == 0 {
        return Err(format!(
            "no magnetometer reading has an accelerometer reading within {max_dt} s"
        ));
    }
    Ok((sum / n as f64, n))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{add, mat_vec, scale};
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};
    use rand_distr::StandardNormal;

    /// Points spread over the unit sphere (a Fibonacci lattice).
    fn directions(n: usize) -> Vec<V3> {
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        (0..n)
            .map(|k| {
                let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
                let r = (1.0 - z * z).sqrt();
                let a = golden * k as f64;
                [r * a.cos(), r * a.sin(), z]
            })
            .collect()
    }

    #[test]
    fn noiseless_spheres_are_recovered_exactly() {
        let c = [0.3, -0.2, 0.1];
        let data: Vec<V3> = directions(200)
            .into_iter()
            .map(|u| add(scale(u, 0.48), c))
            .collect();
        let f = fit_mag(&data).expect("fit");
        for (fc, c) in f.centre.iter().zip(c) {
            assert!((fc - c).abs() < 1e-9, "{f:?}");
        }
        assert!((f.radius - 0.48).abs() < 1e-9 && f.rms < 1e-9, "{f:?}");

        let k = [1.05, 0.97, 1.02];
        let b = [0.2, -0.3, 0.15];
        let s = [[k[0], 0.0, 0.0], [0.0, k[1], 0.0], [0.0, 0.0, k[2]]];
        let data: Vec<V3> = directions(200)
            .into_iter()
            .map(|u| add(mat_vec(&s, scale(u, 9.81)), b))
            .collect();
        let f = fit_accel(&data, 9.81).expect("fit");
        for i in 0..3 {
            assert!((f.gain[i] - k[i]).abs() < 1e-9, "{f:?}");
            assert!((f.bias[i] - b[i]).abs() < 1e-9, "{f:?}");
        }
    }

    #[test]
    fn noisy_fits_stay_within_their_standard_errors() {
        // White noise σ per axis, N readings uniform on the sphere: each centre component
        // has a standard error of about σ·√(3/N) (one third of the readings inform each
        // axis), the radius σ/√N. Bound: 5 standard errors.
        let mut rng = StdRng::seed_from_u64(7);
        let (sigma, n) = (0.03, 600);
        let c = [0.1, 0.05, -0.2];
        let data: Vec<V3> = directions(n)
            .into_iter()
            .map(|u| {
                let mut e = || sigma * rng.sample::<f64, _>(StandardNormal);
                add(add(u, c), [e(), e(), e()])
            })
            .collect();
        let f = fit_mag(&data).expect("fit");
        let se = sigma * (3.0 / n as f64).sqrt();
        for (fc, c) in f.centre.iter().zip(c) {
            assert!((fc - c).abs() < 5.0 * se, "{f:?}");
        }
        assert!(
            (f.radius - 1.0).abs() < 5.0 * sigma / (n as f64).sqrt(),
            "{f:?}"
        );
        assert!((f.rms - sigma).abs() < 0.2 * sigma, "{f:?}");
        // The fit's own standard errors agree with the analytic ones within 30 %.
        for i in 0..3 {
            assert!((f.centre_se[i] / se - 1.0).abs() < 0.3, "{f:?}");
        }
    }

    /// Readings of a unit field `[cos 63°, 0, sin 63°]` with the sensor turned through
    /// every rotation of at most `max_deg` about each axis (a grid), plus `c`.
    fn rotated_within(max_deg: f64, c: V3) -> Vec<V3> {
        let m = [63f64.to_radians().cos(), 0.0, 63f64.to_radians().sin()];
        let steps = 8;
        let mut out = Vec::new();
        for i in 0..=steps {
            for j in 0..=steps {
                for k in 0..=steps {
                    let a = |s: i32| (f64::from(s) / f64::from(steps) * 2.0 - 1.0) * max_deg;
                    let q = crate::math::quat_exp([a(i), a(j), a(k)].map(f64::to_radians));
                    out.push(add(mat_vec(&crate::math::dcm(q), m), c));
                }
            }
        }
        out
    }

    #[test]
    fn the_spread_tells_a_whole_sphere_from_a_small_cap() {
        // (readings, expected spread, tolerance): the sphere and hemisphere values are
        // 1/√3 and 1/√12 (a Fibonacci lattice approximates them within 1 %).
        let hemisphere: Vec<V3> = directions(2000)
            .into_iter()
            .filter(|u| u[2] >= 0.0)
            .collect();
        let cases: Vec<(Vec<V3>, f64, f64)> = vec![
            (directions(2000), 1.0 / 3f64.sqrt(), 0.01),
            (hemisphere, 1.0 / 12f64.sqrt(), 0.01),
            (vec![[1.0, 0.0, 0.0]; 10], 0.0, 1e-12),
        ];
        for (data, want, tol) in &cases {
            let s = spread(data, [0.0; 3], [1.0; 3]);
            assert!((s - want).abs() < *tol, "{s} vs {want}");
        }
        // A sensor turned by ±25° about each axis (the log): the fit converges
        // (noiseless readings), with small residuals, and is flagged; turned all round,
        // it is not.
        let c = [0.1, -0.05, 0.2];
        let small = fit_mag(&rotated_within(25.0, c)).expect("the fit converges");
        assert!(small.spread < MIN_SPREAD && small.rms < 1e-6, "{small:?}");
        let all = fit_mag(&rotated_within(180.0, c)).expect("fit");
        assert!(all.spread > 0.5, "{all:?}");
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        assert!(fit_mag(&[[1.0, 0.0, 0.0]; 3]).is_err());
        assert!(fit_mag(&[[f64::NAN, 0.0, 0.0]; 10]).is_err());
        assert!(fit_accel(&directions(20), -1.0).is_err());
        // All readings at one point: degenerate, must not panic, and says so in user terms.
        for e in [
            fit_mag(&[[1.0, 2.0, 3.0]; 10]).map(|_| ()),
            fit_accel(&[[0.0, 0.0, 0.0]; 10], 9.81).map(|_| ()),
            fit_mag(&[[1e308, -1e308, 1e308]; 10]).map(|_| ()),
        ] {
            if let Err(e) = e {
                assert!(
                    !e.contains("LostPatience") && !e.contains("Numerical"),
                    "{e}"
                );
            }
        }
        assert!(!failure(&TerminationReason::LostPatience).contains("Patience"));
        // Readings at rest (one attitude, noise only) are refused, not fitted to nonsense.
        let mut rng = StdRng::seed_from_u64(3);
        let mut noisy = |c: V3, s: f64| -> Vec<V3> {
            (0..100)
                .map(|_| {
                    let mut e = || s * rng.sample::<f64, _>(StandardNormal);
                    add(c, [e(), e(), e()])
                })
                .collect()
        };
        let e = fit_mag(&noisy([0.45, 0.0, 0.89], 0.03)).expect_err("at rest");
        assert!(e.contains("does not cover enough attitudes"), "{e}");
        let e = fit_accel(&noisy([0.0, 0.0, -9.81], 0.1), 9.81).expect_err("at rest");
        assert!(e.contains("does not cover enough attitudes"), "{e}");
    }
}
