//! Input echoed in messages: [`excerpt`] of a text (bounded, control characters
//! escaped, so a garbage file never floods the terminal), [`num`] for numbers in
//! messages (plain for ordinary magnitudes, scientific otherwise: `1e300`, not 301
//! digits) and [`sig`] for results (a given number of significant digits whatever the
//! unit: a field in tesla prints `3.12346e-6`, not `0.000003`).

/// At most 60 characters of `s`, control characters escaped, for echoing input in a
/// message.
pub fn excerpt(s: &str) -> String {
    let mut out: String = s.chars().take(60).flat_map(char::escape_debug).collect();
    if s.chars().nth(60).is_some() {
        out.push('…');
    }
    out
}

/// A number for a message: plain for ordinary magnitudes (at most 6 decimals),
/// scientific otherwise.
pub fn num(x: f64) -> String {
    if x == 0.0 || (1e-3..1e6).contains(&x.abs()) {
        let s = format!("{x:.6}");
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        format!("{x:e}")
    }
}

/// `x` to `digits` significant digits (at least 1), trailing zeros dropped: plain for
/// magnitudes in `[1e-3, 1e6)`, scientific otherwise; `NaN`, `inf` as they are.
pub fn sig(x: f64, digits: usize) -> String {
    let digits = digits.max(1);
    if !x.is_finite() || x == 0.0 {
        return if x == 0.0 {
            "0".to_owned()
        } else {
            format!("{x}")
        };
    }
    // The decimal exponent after rounding to `digits` (9.9999996 rounds up to 10).
    let rounded: f64 = format!("{:.*e}", digits - 1, x).parse().unwrap_or(x);
    let e = rounded.abs().log10().floor();
    if (-3.0..6.0).contains(&e) {
        let decimals = digits as i64 - 1 - e as i64;
        if decimals < 0 {
            // More integer digits than significant ones: round the last ones to zeros.
            let unit = 10f64.powi(-decimals as i32);
            return format!("{:.0}", (x / unit).round() * unit);
        }
        let decimals = decimals as usize;
        trim(format!("{x:.decimals$}"))
    } else {
        let s = format!("{:.*e}", digits - 1, x);
        match s.split_once('e') {
            Some((mantissa, exp)) => format!("{}e{exp}", trim(mantissa.to_owned())),
            None => s,
        }
    }
}

/// Drops the trailing zeros of a decimal fraction (and a bare point).
fn trim(s: String) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn excerpts_are_bounded_and_escaped_and_numbers_short() {
        assert_eq!(excerpt("a\u{feff}b"), "a\\u{feff}b");
        assert_eq!(excerpt(&"y".repeat(100)).chars().count(), 61);
        assert_eq!(num(0.04), "0.04");
        assert_eq!(num(2.0), "2");
        assert_eq!(num(1e300), "1e300");
        assert_eq!(num(-3e-5), "-3e-5");
        assert_eq!(num(f64::NAN), "NaN");
    }

    #[test]
    fn significant_digits_whatever_the_magnitude() {
        let cases: &[(f64, usize, &str)] = &[
            (3.123456e-6, 6, "3.12346e-6"),
            (-4.5e-5, 6, "-4.5e-5"),
            (0.000_3, 3, "3e-4"),
            (0.001_234_567, 4, "0.001235"),
            (0.453_990_499, 6, "0.45399"),
            (1.05, 6, "1.05"),
            (9.999_999_6, 6, "10"),
            (123_456.7, 6, "123457"),
            (397_169.29, 4, "397200"),
            (-15.55, 2, "-16"),
            (1_234_567.0, 3, "1.23e6"),
            (0.0, 6, "0"),
            (-2.0, 1, "-2"),
            (f64::NAN, 6, "NaN"),
            (f64::NEG_INFINITY, 6, "-inf"),
        ];
        for (x, d, want) in cases {
            assert_eq!(sig(*x, *d), *want, "{x} to {d} digits");
        }
    }
}
