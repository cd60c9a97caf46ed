//! Streaming, bounded line splitting for the data files: [`LineReader`] reads through a
//! `BufReader`, so a file is read only as far as its lines are used (a garbage file is
//! rejected at its first line without reading the rest), ends lines at `\n`, `\r\n` or a
//! lone `\r` (files from old Macs), drops a UTF-8 byte-order mark at the start, and never
//! holds more than [`MAX_LINE_BYTES`] of one line. Each line comes as text or as the
//! reason it is not ([`BadLine`]), so a caller can stop or skip it.

use std::fmt;
use std::io::{BufRead, ErrorKind};

/// The longest line the readers accept (a log row is about 100 bytes, an estimate row of
/// the 40-state filter about 2 kB).
pub const MAX_LINE_BYTES: usize = 64 * 1024;

/// The UTF-8 encoding of U+FEFF, the byte-order mark some editors write first.
const BOM: &[u8] = b"\xEF\xBB\xBF";

/// Why a line is not usable text.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BadLine {
    /// Not UTF-8: the first invalid byte is at this (0-based) byte offset of the line.
    NotUtf8 { at: usize },
    /// Longer than [`MAX_LINE_BYTES`].
    TooLong,
}

impl fmt::Display for BadLine {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BadLine::NotUtf8 { at } => write!(
                f,
                "not UTF-8 text (invalid byte at column {}): expected a text row",
                at + 1
            ),
            BadLine::TooLong => write!(
                f,
                "line longer than {MAX_LINE_BYTES} bytes: expected a text row (is this a data file?)"
            ),
        }
    }
}

/// A line's 1-based number and whether it is text.
pub type Line = (usize, Result<(), BadLine>);

/// Lines of a byte stream with their 1-based numbers.
pub struct LineReader<R> {
    r: R,
    buf: Vec<u8>,
    line: usize,
    /// The previous line was cut at [`MAX_LINE_BYTES`]: its rest is skipped first.
    in_long_line: bool,
    /// Where the current line's text starts in `buf` (after a byte-order mark).
    start: usize,
    /// The current line is UTF-8 text.
    valid: bool,
}

impl<R: BufRead> LineReader<R> {
    pub fn new(r: R) -> Self {
        LineReader {
            r,
            buf: Vec::new(),
            line: 0,
            in_long_line: false,
            start: 0,
            valid: false,
        }
    }

    /// Consumes through the end of the current line.
    fn skip_line(&mut self) -> std::io::Result<()> {
        loop {
            let chunk = fill(&mut self.r)?;
            if chunk.is_empty() {
                return Ok(());
            }
            if let Some(i) = chunk.iter().position(|&b| b == b'\n' || b == b'\r') {
                let cr = chunk[i] == b'\r';
                self.r.consume(i + 1);
                if cr {
                    self.eat_lf()?;
                }
                return Ok(());
            }
            let n = chunk.len();
            self.r.consume(n);
        }
    }

    /// After a `\r`: consumes a following `\n` (a CRLF ending).
    fn eat_lf(&mut self) -> std::io::Result<()> {
        if fill(&mut self.r)?.first() == Some(&b'\n') {
            self.r.consume(1);
        }
        Ok(())
    }

    /// Reads the next line into `buf`: `Ok(false)` at the end of the stream.
    fn read_line(&mut self) -> std::io::Result<Result<bool, BadLine>> {
        self.buf.clear();
        let mut any = false;
        loop {
            let chunk = fill(&mut self.r)?;
            if chunk.is_empty() {
                return Ok(Ok(any));
            }
            any = true;
            let end = chunk.iter().position(|&b| b == b'\n' || b == b'\r');
            let take = end.unwrap_or(chunk.len());
            if self.buf.len() + take > MAX_LINE_BYTES {
                let room = MAX_LINE_BYTES - self.buf.len();
                self.r.consume(room);
                self.in_long_line = true;
                return Ok(Err(BadLine::TooLong));
            }
            self.buf.extend_from_slice(&chunk[..take]);
            match end {
                Some(i) => {
                    let cr = chunk[i] == b'\r';
                    self.r.consume(i + 1);
                    if cr {
                        self.eat_lf()?;
                    }
                    return Ok(Ok(true));
                }
                None => self.r.consume(take),
            }
        }
    }

    /// Advances to the next line: `None` at the end, else its 1-based number and whether
    /// it is text (then [`LineReader::text`] holds it). I/O errors are returned as they are.
    pub fn advance(&mut self) -> std::io::Result<Option<Line>> {
        if std::mem::take(&mut self.in_long_line) {
            self.skip_line()?;
        }
        let read = self.read_line();
        self.start = 0;
        self.valid = false;
        let read = read?;
        self.line += 1;
        let n = self.line;
        match read {
            Ok(false) => Ok(None),
            Err(bad) => Ok(Some((n, Err(bad)))),
            Ok(true) => {
                if n == 1 && self.buf.starts_with(BOM) {
                    self.start = BOM.len();
                }
                match std::str::from_utf8(&self.buf[self.start..]) {
                    Ok(_) => {
                        self.valid = true;
                        Ok(Some((n, Ok(()))))
                    }
                    Err(e) => Ok(Some((
                        n,
                        Err(BadLine::NotUtf8 {
                            at: e.valid_up_to(),
                        }),
                    ))),
                }
            }
        }
    }

    /// Like [`LineReader::advance`], passing over lines that are blank text.
    pub fn advance_nonblank(&mut self) -> std::io::Result<Option<Line>> {
        loop {
            match self.advance()? {
                Some((_, Ok(()))) if self.text().trim().is_empty() => {}
                other => return Ok(other),
            }
        }
    }

    /// The current line's 1-based number (0 before the first).
    pub fn line(&self) -> usize {
        self.line
    }

    /// The current line's text, without its line ending (empty when it is not text).
    pub fn text(&self) -> &str {
        if !self.valid {
            return "";
        }
        std::str::from_utf8(&self.buf[self.start..]).unwrap_or_default()
    }
}

/// `fill_buf`, retried on interruption.
fn fill<R: BufRead>(r: &mut R) -> std::io::Result<&[u8]> {
    loop {
        match r.fill_buf() {
            Ok(_) => break,
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    r.fill_buf()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all(bytes: &[u8]) -> Vec<(usize, Result<String, BadLine>)> {
        let mut r = LineReader::new(std::io::BufReader::with_capacity(7, bytes));
        let mut out = Vec::new();
        while let Some((n, l)) = r.advance().expect("reads") {
            out.push((n, l.map(|()| r.text().to_owned())));
        }
        out
    }

    fn ok(n: usize, s: &str) -> (usize, Result<String, BadLine>) {
        (n, Ok(s.to_owned()))
    }

    #[test]
    fn every_line_ending_splits_and_the_bom_is_dropped() {
        assert_eq!(
            all(b"\xEF\xBB\xBFa,b\r\nc\rd\n\ne"),
            [ok(1, "a,b"), ok(2, "c"), ok(3, "d"), ok(4, ""), ok(5, "e")]
        );
        assert_eq!(all(b"x\r\r\n"), [ok(1, "x"), ok(2, "")]);
        assert_eq!(all(b""), []);
        assert_eq!(all(b"\xEF\xBB\xBF"), [ok(1, "")]);
        // A BOM is dropped on the first line only.
        assert_eq!(all(b"a\n\xEF\xBB\xBFb")[1].0, 2);
        assert!(all(b"a\n\xEF\xBB\xBFb")[1]
            .1
            .as_ref()
            .is_ok_and(|s| s.starts_with('\u{feff}')));
    }

    #[test]
    fn bad_lines_are_reported_and_the_next_line_is_reachable() {
        let mut long = vec![b'x'; MAX_LINE_BYTES + 10];
        long.extend_from_slice(b"\nnext\n\xff\xfe\nlast");
        let lines = all(&long);
        assert_eq!(lines[0], (1, Err(BadLine::TooLong)));
        assert_eq!(lines[1], ok(2, "next"));
        assert_eq!(lines[2], (3, Err(BadLine::NotUtf8 { at: 0 })));
        assert_eq!(lines[3], ok(4, "last"));
    }
}
