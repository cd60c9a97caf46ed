//! Reading the topics of a ULog file the import needs, through PX4's `px4-ulog` stream
//! parser: for each wanted topic (instance 0 only), the wanted fields of every message
//! as `f64` columns (timestamps in µs are exact in `f64` below 2⁵³ µs, 285 years).
//!
//! A file that cannot be opened, is not a ULog file, whose definitions do not parse, or
//! whose data section ends in a broken or cut-off record is an error naming the file
//! (the last two may be read anyway with `partial`: the messages before the break). The
//! parser is run under `catch_unwind` as a last line of defence: should it panic on some
//! hostile file, that is reported as a corrupt file, never as a crash.

use std::collections::HashMap;
use std::io::Read;
use std::path::Path;

use px4_ulog::stream_parser::model::Completeness;
use px4_ulog::stream_parser::model::{FlattenedField, FlattenedFieldType};
use px4_ulog::stream_parser::{read_file_with_simple_callback, Message, SimpleCallbackResult};

use crate::log::FileError;

/// The ULog file magic: `ULog`, then the bytes 0x01 0x12 0x35.
const MAGIC: [u8; 7] = [b'U', b'L', b'o', b'g', 0x01, 0x12, 0x35];

/// The fields of one topic, one column per wanted field present in the log.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Topic {
    names: Vec<String>,
    cols: Vec<Vec<f64>>,
}

impl Topic {
    /// The values of field `name` (as the log names it, e.g. `gyro_rad[0]`).
    pub fn col(&self, name: &str) -> Option<&[f64]> {
        let i = self.names.iter().position(|n| n == name)?;
        self.cols.get(i).map(Vec::as_slice)
    }

    /// The first of `names` that the topic has.
    pub fn first_col(&self, names: &[&str]) -> Option<&[f64]> {
        names.iter().find_map(|n| self.col(n))
    }

    /// The number of messages.
    pub fn len(&self) -> usize {
        self.cols.first().map_or(0, Vec::len)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The topics read, by name, and every topic name of the log (for messages).
#[derive(Clone, Debug, Default)]
pub struct Topics {
    pub topics: HashMap<String, Topic>,
    pub all_names: Vec<String>,
}

impl Topics {
    /// Topic `name` if the log has messages of it.
    pub fn get(&self, name: &str) -> Option<&Topic> {
        self.topics.get(name).filter(|t| !t.is_empty())
    }

    /// The first of `names` the log has messages of, with its name.
    pub fn first(&self, names: &[&'static str]) -> Option<(&'static str, &Topic)> {
        names.iter().find_map(|n| self.get(n).map(|t| (*n, t)))
    }
}

/// What to read: topic names and, per topic, the field names wanted.
pub type Wanted<'a> = &'a [(&'a str, &'a [&'a str])];

/// How a read ended when the data section did not end cleanly.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Broken {
    /// The file ends in the middle of a record.
    Truncated,
    /// A record did not parse.
    Malformed(String),
}

fn file_error(file: &Path, reason: impl std::fmt::Display) -> FileError {
    FileError {
        file: file.to_path_buf(),
        line: 0,
        reason: reason.to_string(),
    }
}

/// Refuses a file that cannot be read or does not start with the ULog magic.
fn check_magic(file: &Path) -> Result<(), FileError> {
    let mut f = std::fs::File::open(file).map_err(|e| file_error(file, e))?;
    let mut head = [0u8; 16];
    let mut n = 0;
    while n < head.len() {
        match f.read(&mut head[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) => return Err(file_error(file, e)),
        }
    }
    if n < head.len() || head[..7] != MAGIC {
        return Err(file_error(
            file,
            "not a ULog file (a PX4 log starts with the bytes `ULog` 01 12 35 and a 16-byte \
             header)",
        ));
    }
    Ok(())
}

/// One field's value in a data message (`NaN` when the bytes are not there).
fn value(data: &[u8], f: &FlattenedField) -> f64 {
    let o = usize::from(f.offset);
    let bytes = |n: usize| data.get(o..o + n);
    let v = match f.field_type {
        FlattenedFieldType::Int8 => bytes(1).map(|b| f64::from(b[0] as i8)),
        FlattenedFieldType::UInt8 | FlattenedFieldType::Bool | FlattenedFieldType::Char => {
            bytes(1).map(|b| f64::from(b[0]))
        }
        FlattenedFieldType::Int16 => bytes(2).map(|b| f64::from(i16::from_le_bytes([b[0], b[1]]))),
        FlattenedFieldType::UInt16 => bytes(2).map(|b| f64::from(u16::from_le_bytes([b[0], b[1]]))),
        FlattenedFieldType::Int32 => bytes(4).map(|b| f64::from(i32::from_le_bytes(four(b)))),
        FlattenedFieldType::UInt32 => bytes(4).map(|b| f64::from(u32::from_le_bytes(four(b)))),
        FlattenedFieldType::Float => bytes(4).map(|b| f64::from(f32::from_le_bytes(four(b)))),
        FlattenedFieldType::Int64 => bytes(8).map(|b| i64::from_le_bytes(eight(b)) as f64),
        FlattenedFieldType::UInt64 => bytes(8).map(|b| u64::from_le_bytes(eight(b)) as f64),
        FlattenedFieldType::Double => bytes(8).map(|b| f64::from_le_bytes(eight(b))),
    };
    v.unwrap_or(f64::NAN)
}

fn four(b: &[u8]) -> [u8; 4] {
    [b[0], b[1], b[2], b[3]]
}

fn eight(b: &[u8]) -> [u8; 8] {
    [b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]
}

/// Per message id: the wanted topic it belongs to and, per column, the field read.
type Plan = Option<(String, Vec<FlattenedField>)>;

/// The reading state the parser's callback fills.
#[derive(Default)]
struct Collect<'a> {
    wanted: Vec<(&'a str, &'a [&'a str])>,
    plans: HashMap<u16, Plan>,
    topics: HashMap<String, Topic>,
    seen: Vec<String>,
}

impl Collect<'_> {
    fn data(&mut self, msg: &px4_ulog::stream_parser::DataMessage) {
        let format = msg.flattened_format;
        let name = format.message_name();
        let (wanted, topics, seen) = (&self.wanted, &mut self.topics, &mut self.seen);
        let plan = self.plans.entry(msg.msg_id).or_insert_with(|| {
            // The first message of this id: note its topic, and plan what to read.
            if !seen.iter().any(|s| s == name) {
                seen.push(name.to_owned());
            }
            if msg.multi_id.value() != 0 {
                return None;
            }
            let (_, fields) = wanted.iter().find(|(t, _)| *t == name)?;
            let read: Vec<FlattenedField> = format
                .fields
                .iter()
                .filter(|f| fields.contains(&f.flattened_field_name.as_str()))
                .cloned()
                .collect();
            let topic = topics.entry(name.to_owned()).or_default();
            if topic.names.is_empty() {
                topic.names = read
                    .iter()
                    .map(|f| f.flattened_field_name.clone())
                    .collect();
                topic.cols = vec![Vec::new(); read.len()];
            }
            Some((name.to_owned(), read))
        });
        let Some((topic, fields)) = plan else { return };
        let Some(t) = topics.get_mut(topic.as_str()) else {
            return;
        };
        // The same topic under a second message id with other fields is ignored.
        if t.names.len() != fields.len() {
            return;
        }
        for (col, f) in t.cols.iter_mut().zip(fields.iter()) {
            col.push(value(msg.data, f));
        }
    }
}

/// Reads the wanted topics of `file`. A data section that ends in a broken record is an
/// error unless `partial`, when it gives what was read before it and how it broke.
pub fn read_topics(
    file: &Path,
    wanted: Wanted<'_>,
    partial: bool,
) -> Result<(Topics, Option<Broken>), FileError> {
    check_magic(file)?;
    let path = file
        .to_str()
        .ok_or_else(|| file_error(file, "the path is not valid UTF-8 (rename the file)"))?;
    let mut c = Collect {
        wanted: wanted.to_vec(),
        ..Collect::default()
    };
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        read_file_with_simple_callback(path, &mut |m: &Message| {
            if let Message::Data(d) = m {
                c.data(d);
            }
            SimpleCallbackResult::KeepReading
        })
    }));
    let completeness = match outcome {
        Ok(Ok(c)) => c,
        Ok(Err(e)) => return Err(file_error(file, definitions_error(&e))),
        Err(_) => {
            return Err(file_error(
                file,
                "the ULog parser failed on this file: it is corrupt",
            ))
        }
    };
    let broken = match completeness {
        Completeness::Complete => None,
        Completeness::Truncated => Some(Broken::Truncated),
        Completeness::MalformedRecord(why) => Some(Broken::Malformed(why)),
    };
    if let (Some(b), false) = (&broken, partial) {
        return Err(file_error(file, broken_message(b)));
    }
    let topics = Topics {
        topics: c.topics,
        all_names: c.seen,
    };
    Ok((topics, broken))
}

fn definitions_error(e: &std::io::Error) -> String {
    if e.kind() == std::io::ErrorKind::Other {
        format!(
            "a corrupt ULog file: its header or message definitions do not parse ({})",
            crate::text::excerpt(&e.to_string())
        )
    } else {
        e.to_string()
    }
}

/// The error of a data section that did not end cleanly.
pub fn broken_message(b: &Broken) -> String {
    format!(
        "{}; `--partial` imports the messages before it",
        broken_what(b)
    )
}

/// What broke in a data section that did not end cleanly.
pub fn broken_what(b: &Broken) -> String {
    match b {
        Broken::Truncated => {
            "the log ends in the middle of a record (a truncated file: the logger lost \
             power, or the file was cut)"
                .to_owned()
        }
        Broken::Malformed(why) => format!(
            "a record of the data section is corrupt ({})",
            crate::text::excerpt(why)
        ),
    }
}
