//! The NEES and NIS on cases with known answers.

use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

use super::error::{mahalanobis, ErrorMap, Part};
use super::*;
use crate::experiments::{demo, run_builtin_checked};
use crate::sim::parse_profile;

/// The orientation filter's layout: a quaternion at 0..4, then six plain elements, the
/// truth in the same order.
fn layout() -> ErrorMap {
    let mut parts = vec![Part::Attitude {
        offset: 0,
        truth: [0, 1, 2, 3],
    }];
    parts.extend((4..10).map(|i| Part::Plain { state: i, truth: i }));
    ErrorMap { parts }
}

fn rot_x(angle: f64) -> [f64; 4] {
    [(angle / 2.0).cos(), (angle / 2.0).sin(), 0.0, 0.0]
}

/// Truth quaternion, estimate, plain errors, the NEES by hand.
type Case = ([f64; 4], [f64; 4], [f64; 6], f64);

/// Hand-checked: with `P = σ² I` the attitude block maps to `4σ² I` (`J Jᵀ = 4 I`), and an
/// error of angle `a` about x has `δθ = (2 sin(a/2), 0, 0)`: NEES `sin²(a/2)/σ²` plus the
/// plain elements' `Σ e²/σ²`. The estimate's sign does not matter; a truth turned by 90°
/// in yaw with the same body error gives the same NEES.
#[test]
fn the_nees_of_hand_checked_errors() {
    let s2 = 1e-4;
    let yaw90 = [0.5f64.sqrt(), 0.0, 0.0, 0.5f64.sqrt()];
    let cases: [Case; 4] = [
        (
            [1.0, 0.0, 0.0, 0.0],
            rot_x(0.02),
            [0.0; 6],
            (0.01f64).sin().powi(2) / s2,
        ),
        (
            [1.0, 0.0, 0.0, 0.0],
            rot_x(0.02).map(|v| -v),
            [0.0; 6],
            (0.01f64).sin().powi(2) / s2,
        ),
        (
            yaw90,
            crate::math::quat_mul(yaw90, rot_x(0.02)),
            [0.0; 6],
            (0.01f64).sin().powi(2) / s2,
        ),
        (
            [1.0, 0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0, 0.0],
            [0.01, 0.0, -0.02, 0.0, 0.0, 0.03],
            14.0,
        ),
    ];
    let map = layout();
    assert_eq!(map.dof(), 9);
    for (qt, qe, plain, want) in cases {
        let x: Vec<f64> = qe.iter().chain(&plain).copied().collect();
        let truth: Vec<f64> = qt.iter().chain(&[0.0; 6]).copied().collect();
        let p = |i: usize, j: usize| if i == j { s2 } else { 0.0 };
        let (e, c) = map.error(&x, &p, &|k| truth[k]);
        let got = mahalanobis(&e, c);
        assert!(
            (got - want).abs() < 1e-9 * want,
            "{qt:?} {qe:?}: {got} against {want}"
        );
    }
}

/// A linear-Gaussian case where the expected NEES is `n`: estimates `x̂ = x + L z` drawn
/// with a full covariance `P = L Lᵀ` (the quaternion's four components correlated with
/// the rest) around a turned truth. `δθ = J x̂_q = J L_q z` exactly (`J q = 0`), so each
/// NEES is `χ²(9)` and the mean of 4000 is within `χ²(36000)/4000` = [8.87, 9.13] (with
/// this seed: 8.985). 5 % of the draws fall outside the single-draw band, ± 0.34 % (the
/// binomial deviation of 4000 draws): the bound [4 %, 6 %] is ± 3 of those (measured:
/// 4.25 %).
#[test]
fn the_nees_of_errors_drawn_from_the_covariance_averages_its_dof() {
    let mut rng = StdRng::seed_from_u64(7);
    let n = 10;
    let l = DMatrix::from_fn(n, n, |i, j| match i.cmp(&j) {
        std::cmp::Ordering::Less => 0.0,
        std::cmp::Ordering::Equal => 0.01 * (1.0 + i as f64),
        std::cmp::Ordering::Greater => 0.004 * rng.sample::<f64, _>(StandardNormal),
    });
    let p = &l * l.transpose();
    let qt = crate::math::normalize4([0.9, 0.1, -0.3, 0.2]);
    let truth: Vec<f64> = qt
        .iter()
        .chain(&[0.5, -0.2, 0.1, 0.01, 0.02, -0.01])
        .copied()
        .collect();
    let map = layout();
    let draws = 4000;
    let (mut sum, mut outside) = (0.0, 0);
    let band = chi2::band(9.0).expect("band");
    for _ in 0..draws {
        let z = DVector::from_fn(n, |_, _| rng.sample::<f64, _>(StandardNormal));
        let x = DVector::from_vec(truth.clone()) + &l * z;
        let (e, c) = map.error(x.as_slice(), &|i, j| p[(i, j)], &|k| truth[k]);
        let v = mahalanobis(&e, c);
        sum += v;
        outside += usize::from(!(band.0..=band.1).contains(&v));
    }
    let mean = sum / draws as f64;
    let (lo, hi) = chi2::mean_band(draws, 9.0).expect("band");
    assert!(
        mean > lo && mean < hi,
        "mean NEES {mean}, band [{lo}, {hi}]"
    );
    let frac = outside as f64 / draws as f64;
    assert!(
        (0.04..0.06).contains(&frac),
        "{frac} outside the single-draw band"
    );
}

/// The recorder's NIS per sensor is the run statistics' mean NIS (`Σ ν²/s` over the
/// accepted rows), computed on another path; its NEES covers the tracking filter's 19
/// states less the quaternion's norm: 18 degrees of freedom.
#[test]
fn the_recorder_agrees_with_the_run_statistics() {
    let mut s = demo(1);
    s.profile = parse_profile("rest:2+box:1", 1).expect("profile");
    let (o, c) = run_builtin_checked(&s).expect("runs");
    assert_eq!(c.dof, 18);
    assert_eq!(c.t, o.result.estimates.t);
    let sum = c.summary(f64::NEG_INFINITY);
    for (name, stat) in &sum.nis {
        let rows: Vec<_> = o
            .result
            .rows
            .iter()
            .filter(|r| r.name.starts_with(&format!("{name}_")))
            .collect();
        let accepted: u64 = rows.iter().map(|r| r.accepted).sum();
        let nis: f64 = rows.iter().map(|r| r.nis_sum).sum();
        assert_eq!(stat.count as u64, accepted, "{name}");
        assert!((stat.mean - nis / accepted as f64).abs() < 1e-12, "{name}");
    }
    assert_eq!(sum.nis.len(), 5);
    assert!(sum.nees.is_some() && sum.attitude.is_some());
}
