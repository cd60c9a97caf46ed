//! Chi-square 95 % bands from `statrs` (a maintained implementation of the regularised
//! incomplete gamma function and its inverse, rather than a hand-written one): the band
//! of one chi-square variable of `dof` degrees of freedom, and the band of the mean of
//! `n` independent ones (`χ²(n·dof) / n`), for a time- or run-averaged NEES or NIS.
//! statrs 0.18's own inverse returns `NaN` for some quantiles (`χ²(1)` at 2.5 %, the
//! test below found it): where it does, the quantile is found by bisection on the
//! crate's CDF (monotone; 200 halvings of a bracket that doubles until it holds it).

use statrs::distribution::{ChiSquared, ContinuousCDF};

/// The two-sided probability a band holds.
pub const COVERAGE: f64 = 0.95;

/// The `[2.5 %, 97.5 %]` quantiles of `χ²(dof)`; `None` unless `dof > 0` and finite.
pub fn band(dof: f64) -> Option<(f64, f64)> {
    if !(dof > 0.0 && dof.is_finite()) {
        return None;
    }
    let d = ChiSquared::new(dof).ok()?;
    let tail = (1.0 - COVERAGE) / 2.0;
    Some((quantile(&d, tail), quantile(&d, 1.0 - tail)))
}

/// The `p` quantile of `d`: the crate's inverse, or bisection on its CDF where that is
/// not finite.
fn quantile(d: &ChiSquared, p: f64) -> f64 {
    let x = d.inverse_cdf(p);
    if x.is_finite() {
        return x;
    }
    let mut hi = 1.0;
    while d.cdf(hi) < p && hi < f64::MAX / 2.0 {
        hi *= 2.0;
    }
    let mut lo = 0.0;
    for _ in 0..200 {
        let mid = lo / 2.0 + hi / 2.0;
        if d.cdf(mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo / 2.0 + hi / 2.0
}

/// The band of the mean of `n` independent `χ²(dof)` variables: `χ²(n·dof) / n`.
pub fn mean_band(n: usize, dof: f64) -> Option<(f64, f64)> {
    let n = n as f64;
    band(n * dof).map(|(lo, hi)| (lo / n, hi / n))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Quantiles from the standard chi-square tables (e.g. NIST/SEMATECH e-Handbook,
    /// table 1.3.6.7.4), to the tables' three decimals.
    #[test]
    fn the_bands_match_the_tabulated_quantiles() {
        let table = [
            (1.0, 0.001, 5.024),
            (2.0, 0.051, 7.378),
            (3.0, 0.216, 9.348),
            (9.0, 2.700, 19.023),
            (19.0, 8.907, 32.852),
            (100.0, 74.222, 129.561),
        ];
        for (dof, lo, hi) in table {
            let (l, h) = band(dof).expect("band");
            assert!(
                (l - lo).abs() < 6e-4 && (h - hi).abs() < 6e-4,
                "{dof}: {l} {h}"
            );
        }
        // The mean of 10 χ²(3): χ²(30)/10, tabulated 16.791 and 46.979.
        let (l, h) = mean_band(10, 3.0).expect("band");
        assert!(
            (l - 1.6791).abs() < 1e-4 && (h - 4.6979).abs() < 1e-4,
            "{l} {h}"
        );
        assert_eq!(band(0.0), None);
        assert_eq!(band(f64::NAN), None);
        assert_eq!(mean_band(0, 3.0), None);
    }
}
