//! The files: the sensor log (`t,sensor,x,y,z`, one sample a row, SI units, `NaN` for a
//! missing axis), the truth (`t` then state element names) and the estimate (`t`, one
//! column per state element `<block>_<i>`, then `var_<block>_<i>`, one row per IMU tick).
//!
//! Reading is all-or-nothing by default: the first malformed row stops the read with the
//! file, the line and the reason, before any output exists; [`BadRows::Skip`] skips and
//! counts malformed rows instead.

use std::fmt;
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::lines::{Line, LineReader};
use crate::text::excerpt;

/// The most distinct sensor names a log may have (a real log has a handful; the bound
/// keeps the name lookup cheap on hostile files).
pub const MAX_SENSORS: usize = 64;

/// The exact header of a sensor log.
pub const LOG_HEADER: &str = "t,sensor,x,y,z";

/// One sensor sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Time of arrival [s].
    pub t: f64,
    /// Index into [`SensorLog::sensors`].
    pub sensor: usize,
    /// The axes (`NaN`: missing).
    pub v: [f64; 3],
    /// The 1-based line of the file it was read from (0: not read from a file).
    pub line: usize,
}

/// A sensor log: the sensor names and the samples in file order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SensorLog {
    pub sensors: Vec<String>,
    pub samples: Vec<Sample>,
}

impl SensorLog {
    /// The index of `name`, added if new.
    pub fn sensor_id(&mut self, name: &str) -> usize {
        match self.sensors.iter().position(|s| s == name) {
            Some(i) => i,
            None => {
                self.sensors.push(name.to_owned());
                self.sensors.len() - 1
            }
        }
    }

    /// Appends a sample of sensor `name`.
    pub fn push(&mut self, t: f64, name: &str, v: [f64; 3]) {
        let sensor = self.sensor_id(name);
        self.samples.push(Sample {
            t,
            sensor,
            v,
            line: 0,
        });
    }

    /// The samples of sensor `name`.
    pub fn of<'a>(&'a self, name: &str) -> impl Iterator<Item = &'a Sample> + 'a {
        let id = self.sensors.iter().position(|s| s == name);
        self.samples.iter().filter(move |s| Some(s.sensor) == id)
    }

    /// Sorts the samples by time, keeping the file order of equal times.
    pub fn sort_by_time(&mut self) {
        self.samples.sort_by(|a, b| a.t.total_cmp(&b.t));
    }
}

/// What to do with a malformed row.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BadRows {
    /// Stop at the first one with its file, line and reason.
    #[default]
    Fail,
    /// Skip it and count it.
    Skip,
}

/// A read or write error with its file and (1-based) line.
#[derive(Clone, Debug, PartialEq)]
pub struct FileError {
    pub file: PathBuf,
    /// 0 when the error is not tied to a line (cannot open, cannot write).
    pub line: usize,
    pub reason: String,
}

impl fmt::Display for FileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            write!(f, "{}: {}", self.file.display(), self.reason)
        } else {
            write!(f, "{}:{}: {}", self.file.display(), self.line, self.reason)
        }
    }
}

impl std::error::Error for FileError {}

impl From<FileError> for String {
    fn from(e: FileError) -> String {
        e.to_string()
    }
}

fn io_error(file: &Path, e: &std::io::Error) -> FileError {
    FileError {
        file: file.to_path_buf(),
        line: 0,
        reason: e.to_string(),
    }
}

type Reader = LineReader<BufReader<std::fs::File>>;

fn open(file: &Path) -> Result<Reader, FileError> {
    let f = std::fs::File::open(file).map_err(|e| io_error(file, &e))?;
    Ok(LineReader::new(BufReader::new(f)))
}

/// Advances `r` to its next non-blank line (see [`LineReader::advance_nonblank`]).
fn next_line<R: BufRead>(file: &Path, r: &mut LineReader<R>) -> Result<Option<Line>, FileError> {
    r.advance_nonblank().map_err(|e| io_error(file, &e))
}

/// Parses a number of a data file: decimal, exponent, `NaN`, `inf` (case-insensitive).
fn number(field: &str, what: &str) -> Result<f64, String> {
    let s = field.trim();
    s.parse::<f64>().map_err(|_| {
        format!(
            "{what}: `{}` is not a number (expected a decimal like 0.25 or 1e-3, or NaN)",
            excerpt(s)
        )
    })
}

fn parse_sample(text: &str, line: usize, log: &mut SensorLog) -> Result<Sample, String> {
    let fields: Vec<&str> = text.split(',').collect();
    if fields.len() != 5 {
        return Err(format!(
            "expected 5 fields (t,sensor,x,y,z), found {}",
            fields.len()
        ));
    }
    let t = number(fields[0], "t")?;
    if !t.is_finite() {
        return Err(format!(
            "t: `{}` is not a finite time (expected seconds, e.g. 0.04)",
            excerpt(fields[0].trim())
        ));
    }
    let name = fields[1].trim();
    if log.sensors.len() >= MAX_SENSORS && !log.sensors.iter().any(|s| s == name) {
        return Err(format!(
            "sensor: `{}` would be the log's {}th sensor name: expected at most {MAX_SENSORS} \
             (is the second column the sensor?)",
            excerpt(name),
            MAX_SENSORS + 1
        ));
    }
    if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return Err(format!(
            "sensor: `{}` is not a sensor name (expected letters, digits and `_`)",
            excerpt(name)
        ));
    }
    let mut v = [0.0; 3];
    for (slot, (field, axis)) in v.iter_mut().zip(fields[2..].iter().zip(["x", "y", "z"])) {
        let value = number(field, axis)?;
        if value.is_infinite() {
            return Err(format!(
                "{axis}: infinite value (expected a finite number, or NaN for a missing axis)"
            ));
        }
        *slot = value;
    }
    Ok(Sample {
        t,
        sensor: log.sensor_id(name),
        v,
        line,
    })
}

fn line_error(file: &Path, line: usize, reason: impl fmt::Display) -> FileError {
    FileError {
        file: file.to_path_buf(),
        line,
        reason: reason.to_string(),
    }
}

/// Reads a sensor log, streaming: the first malformed row stops the read (or is skipped
/// and counted with [`BadRows::Skip`]) without reading further. Returns the log and the
/// number of skipped rows. The header must be right in either mode.
pub fn read_log(file: &Path, bad: BadRows) -> Result<(SensorLog, usize), FileError> {
    read_log_from(file, open(file)?, bad)
}

/// [`read_log`] from a stream (`file` names it in errors).
pub fn read_log_from<R: BufRead>(
    file: &Path,
    mut r: LineReader<R>,
    bad: BadRows,
) -> Result<(SensorLog, usize), FileError> {
    match next_line(file, &mut r)? {
        Some((_, Ok(()))) if r.text().trim() == LOG_HEADER => {}
        Some((n, Ok(()))) => {
            return Err(line_error(
                file,
                n,
                format!(
                    "the header must be `{LOG_HEADER}`, found `{}`",
                    excerpt(r.text().trim())
                ),
            ))
        }
        Some((n, Err(b))) => return Err(line_error(file, n, format!("header: {b}"))),
        None => {
            return Err(line_error(
                file,
                1,
                format!("empty file: expected the header `{LOG_HEADER}`"),
            ))
        }
    }
    let mut log = SensorLog::default();
    let mut skipped = 0;
    while let Some((n, text)) = next_line(file, &mut r)? {
        let row = text
            .map_err(|b| b.to_string())
            .and_then(|()| parse_sample(r.text(), n, &mut log));
        match (row, bad) {
            (Ok(s), _) => log.samples.push(s),
            (Err(reason), BadRows::Fail) => return Err(line_error(file, n, reason)),
            (Err(_), BadRows::Skip) => skipped += 1,
        }
    }
    Ok((log, skipped))
}

/// Writes a sensor log (times with microsecond resolution, values to 17 significant digits).
pub fn write_log(file: &Path, log: &SensorLog) -> Result<(), FileError> {
    write_with(file, |w| {
        writeln!(w, "{LOG_HEADER}")?;
        for s in &log.samples {
            let name = log.sensors.get(s.sensor).map_or("?", String::as_str);
            writeln!(
                w,
                "{:.6},{name},{:e},{:e},{:e}",
                s.t, s.v[0], s.v[1], s.v[2]
            )?;
        }
        Ok(())
    })
}

/// Writes `file` whole or not at all ([`crate::atomic::write_file`]).
fn write_with(
    file: &Path,
    body: impl FnOnce(&mut BufWriter<&mut std::fs::File>) -> std::io::Result<()>,
) -> Result<(), FileError> {
    crate::atomic::write_file(file, body)
}

/// A numeric table with a header whose first column is `t` (truth and estimate files).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    /// Column names after `t`.
    pub columns: Vec<String>,
    pub t: Vec<f64>,
    /// One row per time, `columns.len()` values each.
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    pub fn new(columns: Vec<String>) -> Self {
        Table {
            columns,
            t: Vec::new(),
            rows: Vec::new(),
        }
    }

    /// The index of a column.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// The values of a column over time.
    pub fn series(&self, name: &str) -> Option<Vec<f64>> {
        let c = self.column(name)?;
        Some(
            self.rows
                .iter()
                .map(|r| r.get(c).copied().unwrap_or(f64::NAN))
                .collect(),
        )
    }

    /// Linear interpolation of column `c` at time `t` (clamped at the ends).
    pub fn at(&self, c: usize, t: f64) -> Option<f64> {
        let k = self.t.partition_point(|&x| x < t);
        let get = |i: usize| self.rows.get(i).and_then(|r| r.get(c)).copied();
        if k == 0 {
            return get(0);
        }
        if k >= self.t.len() {
            return get(self.t.len().checked_sub(1)?);
        }
        let (t0, t1) = (self.t[k - 1], self.t[k]);
        let (a, b) = (get(k - 1)?, get(k)?);
        if t1 <= t0 {
            return Some(b);
        }
        Some(a + (b - a) * (t - t0) / (t1 - t0))
    }
}

/// Reads a table file (`t,<col>,…`), all-or-nothing, streaming.
pub fn read_table(file: &Path) -> Result<Table, FileError> {
    let mut r = open(file)?;
    let names: Vec<String> = match next_line(file, &mut r)? {
        Some((_, Ok(()))) => r.text().split(',').map(|s| s.trim().to_owned()).collect(),
        Some((n, Err(b))) => return Err(line_error(file, n, format!("header: {b}"))),
        None => {
            return Err(line_error(
                file,
                1,
                "empty file: expected a header `t,<column>,…`",
            ))
        }
    };
    if names.first().map(String::as_str) != Some("t") {
        return Err(line_error(
            file,
            r.line(),
            format!(
                "the first column must be `t`, found `{}`",
                excerpt(names.first().map_or("", String::as_str))
            ),
        ));
    }
    let mut table = Table::new(names[1..].to_vec());
    while let Some((n, text)) = next_line(file, &mut r)? {
        text.map_err(|b| line_error(file, n, b))?;
        let values = table_row(r.text(), &names).map_err(|e| line_error(file, n, e))?;
        table.t.push(values[0]);
        table.rows.push(values[1..].to_vec());
    }
    Ok(table)
}

/// The numbers of one table row, one per column of `names`.
fn table_row(line: &str, names: &[String]) -> Result<Vec<f64>, String> {
    let fields: Vec<&str> = line.split(',').collect();
    if fields.len() != names.len() {
        return Err(format!(
            "expected {} fields, found {}",
            names.len(),
            fields.len()
        ));
    }
    fields
        .iter()
        .zip(names)
        .map(|(f, name)| number(f, name))
        .collect()
}

/// Writes a table file.
pub fn write_table(file: &Path, table: &Table) -> Result<(), FileError> {
    write_with(file, |w| {
        write_table_header(w, &table.columns)?;
        for (t, row) in table.t.iter().zip(&table.rows) {
            write_table_row(w, *t, row)?;
        }
        Ok(())
    })
}

/// The header line of a table file: `t` and the columns.
pub fn write_table_header(w: &mut impl Write, columns: &[String]) -> std::io::Result<()> {
    write!(w, "t")?;
    for c in columns {
        write!(w, ",{c}")?;
    }
    writeln!(w)
}

/// One row of a table file (time to the microsecond, values to 17 significant digits).
pub fn write_table_row(w: &mut impl Write, t: f64, row: &[f64]) -> std::io::Result<()> {
    write!(w, "{t:.6}")?;
    for v in row {
        write!(w, ",{v:e}")?;
    }
    writeln!(w)
}

/// The columns of an estimate file for these state names: the names, then `var_<name>`.
pub fn estimate_columns(state_names: &[&str]) -> Vec<String> {
    state_names
        .iter()
        .map(|n| (*n).to_owned())
        .chain(state_names.iter().map(|n| format!("var_{n}")))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str, text: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("runtime_log_{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let p = dir.join(name);
        std::fs::write(&p, text).expect("write");
        p
    }

    #[test]
    fn malformed_logs_report_line_and_reason() {
        let cases: &[(&str, usize, &str)] = &[
            ("t,sensor,x,y\n", 1, "header must be"),
            ("", 1, "empty file"),
            (
                "t,sensor,x,y,z\n0,gyro,1,2,3\n0.04,gyro,1,2\n",
                3,
                "expected 5 fields",
            ),
            (
                "t,sensor,x,y,z\n0,gyro,1,abc,3\n",
                2,
                "y: `abc` is not a number",
            ),
            ("t,sensor,x,y,z\nnan,gyro,1,2,3\n", 2, "not a finite time"),
            ("t,sensor,x,y,z\n0,gy ro,1,2,3\n", 2, "not a sensor name"),
            ("t,sensor,x,y,z\n0,gyro,1,inf,3\n", 2, "infinite"),
        ];
        for (i, (text, line, reason)) in cases.iter().enumerate() {
            let p = temp(&format!("bad{i}.csv"), text);
            let e = read_log(&p, BadRows::Fail).expect_err(text);
            assert_eq!(e.line, *line, "{text:?}: {e}");
            assert!(e.reason.contains(reason), "{text:?}: {e}");
            assert!(e.to_string().starts_with(&p.display().to_string()));
        }
    }

    #[test]
    fn skip_mode_counts_bad_rows_and_nan_is_a_missing_axis() {
        let p = temp(
            "skip.csv",
            "t,sensor,x,y,z\n0,gyro,1,2,3\nbad\n0.04,mag,NaN,0.5,1e-3\n0.08,gyro,1,x,3\n",
        );
        let (log, skipped) = read_log(&p, BadRows::Skip).expect("reads");
        assert_eq!(skipped, 2);
        assert_eq!(log.samples.len(), 2);
        assert_eq!(log.sensors, ["gyro", "mag"]);
        assert!(log.samples[1].v[0].is_nan());
        assert_eq!(log.samples[1].v[2], 1e-3);
    }

    #[test]
    fn log_and_table_round_trip() {
        let mut log = SensorLog::default();
        log.push(0.0, "gyro", [0.1, -0.2, 0.3]);
        log.push(0.14, "mag", [f64::NAN, 1.0 / 3.0, 2.0]);
        let p = temp("rt.csv", "");
        write_log(&p, &log).expect("write");
        let (back, _) = read_log(&p, BadRows::Fail).expect("read");
        assert_eq!(back.sensors, log.sensors);
        // Read back with its line in the file (the header is line 1).
        let first = Sample {
            line: 2,
            ..log.samples[0]
        };
        assert_eq!(back.samples[0], first);
        assert_eq!(back.samples[1].v[1], 1.0 / 3.0);
        let mut t = Table::new(estimate_columns(&["q_0", "b_g_2"]));
        t.t.push(0.04);
        t.rows.push(vec![1.0, 0.5, 0.25, 1e-9]);
        let q = temp("t.csv", "");
        write_table(&q, &t).expect("write");
        let text = std::fs::read_to_string(&q).expect("read");
        assert!(text.starts_with("t,q_0,b_g_2,var_q_0,var_b_g_2\n"));
        assert_eq!(read_table(&q).expect("read"), t);
        assert_eq!(t.at(1, 1.0), Some(0.5));
    }

    #[test]
    fn a_log_of_ever_new_sensor_names_is_refused_at_the_first_too_many() {
        let mut text = String::from("t,sensor,x,y,z\n");
        for k in 0..100 {
            text.push_str(&format!("0,s{k},1,2,3\n"));
        }
        let e = read_log(&temp("names.csv", &text), BadRows::Fail).expect_err("too many");
        assert_eq!(e.line, MAX_SENSORS + 2, "{e}");
        assert!(e.reason.contains("at most 64"), "{e}");
        let (log, skipped) = read_log(&temp("names.csv", &text), BadRows::Skip).expect("skips");
        assert_eq!(
            (log.sensors.len(), skipped),
            (MAX_SENSORS, 100 - MAX_SENSORS)
        );
    }

    #[test]
    fn bom_and_cr_only_logs_read_like_plain_ones() {
        let plain = "t,sensor,x,y,z\n0,gyro,1,2,3\n0.04,mag,0.25,0.5,1e-3\n";
        let (want, _) = read_log(&temp("plain.csv", plain), BadRows::Fail).expect("plain");
        for (name, text) in [
            ("bom.csv", format!("\u{feff}{plain}")),
            ("cr.csv", plain.replace('\n', "\r")),
            ("crlf.csv", plain.replace('\n', "\r\n")),
        ] {
            let (log, _) = read_log(&temp(name, &text), BadRows::Fail).expect(name);
            assert_eq!(log, want, "{name}");
        }
        // A CR-only log with a bad row points at that row, not at the whole file.
        let p = temp(
            "crbad.csv",
            "t,sensor,x,y,z\r0,gyro,1,2,3\r0.04,gyro,zz,1,1\r",
        );
        let e = read_log(&p, BadRows::Fail).expect_err("bad row");
        assert_eq!(e.line, 3, "{e}");
        assert!(e.reason.len() < 200, "{e}");
    }

    #[test]
    fn non_utf8_and_overlong_rows_are_refused_at_their_line_or_skipped() {
        let mut bytes = b"t,sensor,x,y,z\n0,gyro,1,2,3\n0.04,gyro,\xff,1,1\n".to_vec();
        bytes.extend(vec![b'7'; crate::lines::MAX_LINE_BYTES + 1]);
        bytes.extend(b"\n0.08,gyro,1,2,3\n");
        let p = temp("nonutf8.csv", "");
        std::fs::write(&p, &bytes).expect("write");
        let e = read_log(&p, BadRows::Fail).expect_err("not UTF-8");
        assert_eq!(e.line, 3, "{e}");
        assert!(e.reason.contains("not UTF-8"), "{e}");
        let (log, skipped) = read_log(&p, BadRows::Skip).expect("skips");
        assert_eq!((log.samples.len(), skipped), (2, 2));
        assert_eq!(log.samples[1].line, 5);
    }

    /// A stream that counts the bytes read from it.
    struct Counting<'a> {
        inner: &'a [u8],
        read: std::rc::Rc<std::cell::Cell<usize>>,
    }

    impl std::io::Read for Counting<'_> {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            let n = self.inner.read(buf)?;
            self.read.set(self.read.get() + n);
            Ok(n)
        }
    }

    #[test]
    fn a_garbage_log_is_refused_at_its_first_line_without_reading_the_rest() {
        // 8 MB of pseudo-random bytes (a xorshift), newlines included.
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        let garbage: Vec<u8> = (0..8 << 20)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                x as u8
            })
            .collect();
        for bad in [BadRows::Fail, BadRows::Skip] {
            let read = std::rc::Rc::new(std::cell::Cell::new(0));
            let stream = Counting {
                inner: &garbage,
                read: read.clone(),
            };
            let r = LineReader::new(BufReader::new(stream));
            let e = read_log_from(Path::new("garbage.csv"), r, bad).expect_err("garbage");
            assert!(e.line >= 1 && e.line <= 2, "{e}");
            assert!(
                read.get() <= crate::lines::MAX_LINE_BYTES + 16 * 1024,
                "{}",
                read.get()
            );
        }
    }

    #[test]
    fn tables_stream_too_and_refuse_bad_rows_at_their_line() {
        let p = temp("table.csv", "\u{feff}t,q_0\r0,1\r0.04,x\r");
        let e = read_table(&p).expect_err("bad");
        assert_eq!(e.line, 3, "{e}");
        let p = temp("table_ok.csv", "t,q_0\r\n0,1\r\n");
        assert_eq!(read_table(&p).expect("reads").rows, [vec![1.0]]);
    }
}
