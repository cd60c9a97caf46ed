//! Input echoed in messages: [`excerpt`] of a text (bounded, control characters
//! escaped, so a garbage file never floods the terminal) and [`num`] for numbers
//! (plain for ordinary magnitudes, scientific otherwise: `1e300`, not 301 digits).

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
}
