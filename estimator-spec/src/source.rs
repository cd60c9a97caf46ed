//! The source text as the front end reads it: a leading byte-order mark is dropped and
//! a carriage return that does not start a CRLF pair ends a line like a line feed (it
//! is replaced by one, which keeps every byte offset). Every span, line and column of a
//! diagnostic refers to this text, which is also what diagnostics render.

use std::borrow::Cow;

const BOM: char = '\u{feff}';

/// `source` without its byte-order mark, with lone CRs turned into LFs.
pub fn normalize(source: &str) -> Cow<'_, str> {
    let text = source.strip_prefix(BOM).unwrap_or(source);
    if !has_lone_cr(text) {
        return Cow::Borrowed(text);
    }
    let bytes = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    for (i, c) in text.char_indices() {
        let lone = c == '\r' && bytes.get(i + 1) != Some(&b'\n');
        out.push(if lone { '\n' } else { c });
    }
    Cow::Owned(out)
}

fn has_lone_cr(text: &str) -> bool {
    let bytes = text.as_bytes();
    bytes
        .iter()
        .enumerate()
        .any(|(i, &b)| b == b'\r' && bytes.get(i + 1) != Some(&b'\n'))
}

#[cfg(test)]
mod tests {
    use super::normalize;

    #[test]
    fn bom_is_dropped_and_lone_crs_end_lines() {
        assert_eq!(normalize("\u{feff}a\nb"), "a\nb");
        assert_eq!(normalize("a\rb\r\nc\r"), "a\nb\r\nc\n");
        assert_eq!(normalize("plain\n"), "plain\n");
        assert_eq!(normalize("é\rü"), "é\nü");
    }
}
