//! The run configuration of `estc run --config` (its keys are documented in
//! [`crate::run`]): parsed from TOML with every error located — line, column and key, from
//! the spans of `toml`'s document parser — and checked against the filter before anything
//! runs, like the spec: names exist, lengths match, every number is finite, variances and
//! initial variances are positive, noise densities non-negative, gates and bounds positive
//! (`inf` allowed: no gate, no bound), `every ≥ 1`, `max_gap` within its limit, and every
//! quaternion state non-zero (then normalised).

use std::collections::BTreeMap;
use std::fmt;
use std::ops::Range as Span;

use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::Deserialize;

use crate::align::Align;
use crate::filter::{select_rows, select_states, DynFilter, Range};
use crate::imu::ImuMode;
use crate::lockout::DEFAULT_GATE_TIMEOUT;
use crate::plausible::default_bound;
use crate::run::{Timing, DEFAULT_MAX_GAP, MAX_GAP_LIMIT};
use crate::spec::{Compass, SpecInfo};
use crate::text::num;
use estimator_spec::limits::MAX_DELAY;

/// The largest run config file read [bytes].
pub const MAX_CONFIG_BYTES: u64 = 1 << 20;

/// One number (filling the whole field) or one per element (a matrix row-major).
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    One(f64),
    Many(Vec<f64>),
}

impl Values {
    fn fill(&self, out: &mut [f64]) -> Result<(), String> {
        match self {
            Values::One(v) => out.iter_mut().for_each(|o| *o = *v),
            Values::Many(v) if v.len() == out.len() => out.copy_from_slice(v),
            Values::Many(v) => {
                return Err(format!("{} values given, {} expected", v.len(), out.len()))
            }
        }
        Ok(())
    }
}

/// A number of a list: any other value, a nested list in particular, is an error that
/// says what is expected.
struct Number(f64);

struct NumberVisitor;

impl<'de> Visitor<'de> for NumberVisitor {
    type Value = f64;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a number")
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<f64, E> {
        Ok(v)
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<f64, E> {
        Ok(v as f64)
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<f64, E> {
        Ok(v as f64)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, _: A) -> Result<f64, A::Error> {
        Err(de::Error::custom(
            "a nested list: expected a flat list of numbers (a matrix row-major, e.g. \
             S_a = [1, 0, 0, 0, 1, 0, 0, 0, 1])",
        ))
    }
}

impl<'de> Deserialize<'de> for Number {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(NumberVisitor).map(Number)
    }
}

struct ValuesVisitor;

impl<'de> Visitor<'de> for ValuesVisitor {
    type Value = Values;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a number or a flat list of numbers")
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Values, E> {
        Ok(Values::One(v))
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Values, E> {
        Ok(Values::One(v as f64))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Values, E> {
        Ok(Values::One(v as f64))
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Values, A::Error> {
        let mut v = Vec::new();
        while let Some(Number(x)) = seq.next_element()? {
            v.push(x);
        }
        Ok(Values::Many(v))
    }
}

impl<'de> Deserialize<'de> for Values {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(ValuesVisitor)
    }
}

/// A row's decimation: fused when `(tick + phase) % every == 0`.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(
    deny_unknown_fields,
    expecting = "a table like { every = 3, phase = 0 }"
)]
pub struct Every {
    pub every: u32,
    #[serde(default)]
    pub phase: u32,
}

/// The overrides of a run (see [`crate::run`] for the TOML form).
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    #[serde(default)]
    pub tick: Option<String>,
    #[serde(default)]
    pub timing: Timing,
    /// The longest span the filter predicts over [s] (default [`DEFAULT_MAX_GAP`]).
    #[serde(default)]
    pub max_gap: Option<f64>,
    /// Seconds of gated samples after which a measurement's gate is reopened (default
    /// [`DEFAULT_GATE_TIMEOUT`]; `inf`: never).
    #[serde(default)]
    pub gate_timeout: Option<f64>,
    #[serde(default)]
    pub params: BTreeMap<String, Values>,
    #[serde(default)]
    pub init: BTreeMap<String, Values>,
    #[serde(default)]
    pub init_var: BTreeMap<String, Values>,
    #[serde(default)]
    pub disable: Vec<String>,
    #[serde(default)]
    pub inhibit: Vec<String>,
    #[serde(default)]
    pub gate: BTreeMap<String, f64>,
    /// Absolute plausibility bound per measurement ([`crate::plausible`]).
    #[serde(default)]
    pub bound: BTreeMap<String, f64>,
    #[serde(default)]
    pub schedule: BTreeMap<String, Every>,
    /// How a fast IMU keeps the spec's tuning ([`crate::imu`]; default `scale`).
    #[serde(default)]
    pub imu: Option<ImuMode>,
    /// The period the IMU variances are per sample of [s] (default: the spec's `period`).
    #[serde(default)]
    pub imu_period: Option<f64>,
    /// The IMU sensors (default [`DEFAULT_IMU`] and the tick sensor).
    #[serde(default)]
    pub imu_sensors: Option<Vec<String>>,
    /// Per measurement: how late its samples arrive [s], overriding the spec's `delay`.
    #[serde(default)]
    pub delay: BTreeMap<String, f64>,
    /// Per measurement: the log sensor that feeds it (default: the sensor of its name).
    #[serde(default)]
    pub feed: BTreeMap<String, String>,
    /// Coarse alignment of the attitude from the log's first samples ([`crate::align`]).
    #[serde(default)]
    pub align: Option<Align>,
    /// Where each key was in the TOML text (empty for a config built in code).
    #[serde(skip)]
    positions: Positions,
}

/// The IMU sensors by default, when the log has them.
pub const DEFAULT_IMU: [&str; 2] = ["gyro", "accel"];

/// The longest `imu_period` a config may set [s].
pub const MAX_IMU_PERIOD: f64 = 1.0;

/// How the run loop treats the IMU sensors ([`crate::imu`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Imu {
    /// `Scale` or `Average` (`PerSample` is `Plan::imu = None`).
    pub mode: ImuMode,
    /// The period the spec's IMU variances are per sample of [s].
    pub period: f64,
    pub sensors: Vec<String>,
}

/// What the run loop needs besides the filter's own settings ([`RunConfig::apply`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// Per row: its decimation.
    pub schedule: Vec<Every>,
    /// Per measurement (in the filter's order): the absolute bound of its rows' values.
    pub bounds: Vec<f64>,
    /// The longest span the filter predicts over [s].
    pub max_gap: f64,
    /// Seconds of gated samples after which a measurement's gate is reopened
    /// ([`crate::lockout`]).
    pub gate_timeout: f64,
    /// The sensor whose samples are the IMU ticks (default `gyro`, else `accel`).
    pub tick: Option<String>,
    pub timing: Timing,
    /// Per measurement: how late its samples arrive [s] (0: fused at arrival).
    pub delays: Vec<f64>,
    /// Per measurement: the reference field and attitude input of a `compass` one.
    pub compass: Vec<Option<Compass>>,
    /// The IMU's rate handling (`None`: every sample fused with the spec's variance).
    pub imu: Option<Imu>,
    /// Per measurement: the log sensor feeding it (`None`: the sensor of its name).
    pub feed: Vec<Option<String>>,
    /// The initial attitude from the log's first samples (`None`: the spec's).
    pub align: Option<Align>,
}

impl Plan {
    /// The plan of a run without overrides, for a filter of `crate::filter::by_name`
    /// (its shipped spec's period, delays and compass references).
    pub fn defaults(f: &dyn DynFilter) -> Self {
        Self::for_spec(f, &SpecInfo::for_filter(f))
    }

    /// The plan of a run without overrides of `f`, built from a spec with `info`.
    pub fn for_spec(f: &dyn DynFilter, info: &SpecInfo) -> Self {
        let meas = f.measurements();
        let of = |name: &str| info.measurement(name);
        Plan {
            feed: vec![None; meas.len()],
            align: None,
            delays: meas
                .iter()
                .map(|m| of(&m.name).map_or(0.0, |i| i.delay))
                .collect(),
            compass: meas
                .iter()
                .map(|m| of(&m.name).and_then(|i| i.compass.clone()))
                .collect(),
            imu: info.period.map(|period| Imu {
                mode: ImuMode::Scale,
                period,
                sensors: DEFAULT_IMU.map(str::to_owned).to_vec(),
            }),
            schedule: vec![Every { every: 1, phase: 0 }; f.row_names().len()],
            // The spec's own bound where it has one, else the default for the name.
            bounds: f
                .measurements()
                .iter()
                .map(|m| {
                    f.param(&format!("bound_{}", m.name))
                        .and_then(|b| b.first().copied())
                        .filter(|b| b.is_finite())
                        .unwrap_or_else(|| default_bound(&m.name))
                })
                .collect(),
            max_gap: DEFAULT_MAX_GAP,
            gate_timeout: DEFAULT_GATE_TIMEOUT,
            tick: None,
            timing: Timing::default(),
        }
    }
}

/// A config error: where (1-based line and column, 0 when unknown), which key, and what
/// was expected.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ConfigError {
    pub line: usize,
    pub column: usize,
    /// The dotted key (`init_var.b_g`), empty when the error is not in one.
    pub key: String,
    pub reason: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line > 0 {
            write!(f, "{}:{}: ", self.line, self.column)?;
        }
        if !self.key.is_empty() {
            write!(f, "{}: ", self.key)?;
        }
        f.write_str(&self.reason)
    }
}

impl ConfigError {
    /// The error prefixed with the config file: `file:line:column: key: reason`.
    pub fn in_file(&self, file: &std::path::Path) -> String {
        if self.line > 0 {
            format!("{}:{self}", file.display())
        } else {
            format!("{}: {self}", file.display())
        }
    }
}

impl std::error::Error for ConfigError {}

impl From<ConfigError> for String {
    fn from(e: ConfigError) -> String {
        e.to_string()
    }
}

/// One key of the document: its dotted path, where its key and value are.
#[derive(Clone, Debug, PartialEq)]
struct Entry {
    path: String,
    key: Span<usize>,
    value: Span<usize>,
}

/// The keys of a TOML document and a byte-offset → line:column map.
#[derive(Clone, Debug, Default, PartialEq)]
struct Positions {
    entries: Vec<Entry>,
    /// Byte offset of each line's start.
    line_starts: Vec<usize>,
    text: String,
}

impl Positions {
    fn new(text: &str, doc: &toml::de::DeTable<'_>) -> Self {
        let mut p = Positions {
            entries: Vec::new(),
            line_starts: std::iter::once(0)
                .chain(text.match_indices('\n').map(|(i, _)| i + 1))
                .collect(),
            text: text.to_owned(),
        };
        p.walk("", doc);
        p
    }

    fn walk(&mut self, prefix: &str, table: &toml::de::DeTable<'_>) {
        for (k, v) in table {
            let path = if prefix.is_empty() {
                k.get_ref().to_string()
            } else {
                format!("{prefix}.{}", k.get_ref())
            };
            self.entries.push(Entry {
                path: path.clone(),
                key: k.span(),
                value: v.span(),
            });
            self.walk_value(&path, v.get_ref());
        }
    }

    /// Records the elements of an array value as `path[i]`, and walks nested tables.
    fn walk_value(&mut self, path: &str, v: &toml::de::DeValue<'_>) {
        match v {
            toml::de::DeValue::Table(t) => self.walk(path, t),
            toml::de::DeValue::Array(a) => {
                for (i, e) in a.into_iter().enumerate() {
                    let path = format!("{path}[{i}]");
                    self.entries.push(Entry {
                        path: path.clone(),
                        key: e.span(),
                        value: e.span(),
                    });
                    self.walk_value(&path, e.get_ref());
                }
            }
            _ => {}
        }
    }

    /// 1-based line and column (in characters) of a byte offset.
    fn line_col(&self, offset: usize) -> (usize, usize) {
        let line = self.line_starts.partition_point(|&s| s <= offset).max(1);
        let start = self.line_starts.get(line - 1).copied().unwrap_or(0);
        let end = offset.min(self.text.len());
        let column = self
            .text
            .get(start..end)
            .map_or(end.saturating_sub(start), |s| s.chars().count());
        (line, column + 1)
    }

    /// The innermost key whose key or value contains byte `offset`.
    fn key_at(&self, offset: usize) -> Option<&Entry> {
        let contains = |s: &Span<usize>| s.start <= offset && offset < s.end.max(s.start + 1);
        self.entries
            .iter()
            .filter(|e| contains(&e.key) || contains(&e.value))
            .min_by_key(|e| e.value.end - e.value.start)
    }

    /// The position of key `path`'s value, or of the key itself; a path the text does not
    /// spell (`schedule.x.every` given as a list) is located at its nearest enclosing key
    /// (0:0 when none).
    fn of(&self, path: &str, at_key: bool) -> (usize, usize) {
        let mut p = path;
        loop {
            if let Some(e) = self.entries.iter().find(|e| e.path == p) {
                return self.line_col(if at_key { e.key.start } else { e.value.start });
            }
            match p.rfind('.') {
                Some(i) => p = &p[..i],
                None => return (0, 0),
            }
        }
    }
}

/// A TOML error located by its span.
fn toml_error(e: &toml::de::Error, positions: Option<&Positions>, text: &str) -> ConfigError {
    let fallback = Positions {
        line_starts: std::iter::once(0)
            .chain(text.match_indices('\n').map(|(i, _)| i + 1))
            .collect(),
        text: text.to_owned(),
        ..Positions::default()
    };
    let p = positions.unwrap_or(&fallback);
    let start = e.span().map_or(0, |s| s.start);
    let (line, column) = p.line_col(start);
    ConfigError {
        line,
        column,
        key: p.key_at(start).map(|e| e.path.clone()).unwrap_or_default(),
        reason: e.message().trim().to_owned(),
    }
}

/// What a `Params` field is, by its name: the generated `q_<block>` (noise density),
/// `r_<measurement>` (variance), `gate_<measurement>`, the safeguards' `floor_<block>`,
/// `ceiling_<block>` and `prediction_limit`, or a spec parameter.
enum ParamKind {
    NoiseDensity,
    Variance,
    Gate,
    Floor,
    Ceiling,
    Spec,
}

fn param_kind(f: &dyn DynFilter, field: &str) -> ParamKind {
    let is = |prefix: &str, names: &[Range]| {
        field
            .strip_prefix(prefix)
            .is_some_and(|rest| names.iter().any(|r| r.name == rest))
    };
    if is("q_", &f.blocks()) {
        ParamKind::NoiseDensity
    } else if is("r_", &f.measurements()) {
        ParamKind::Variance
    } else if is("gate_", &f.measurements()) {
        ParamKind::Gate
    } else if is("floor_", &f.blocks()) {
        ParamKind::Floor
    } else if is("ceiling_", &f.blocks()) || field == "prediction_limit" {
        ParamKind::Ceiling
    } else {
        ParamKind::Spec
    }
}

/// Checks one number: `what` says what it must be.
fn check(v: f64, ok: bool, what: &str) -> Result<(), String> {
    if ok {
        Ok(())
    } else {
        Err(format!("{} is not {what}", num(v)))
    }
}

fn positive_finite(v: f64) -> Result<(), String> {
    check(
        v,
        v > 0.0 && v.is_finite(),
        "a positive finite number (> 0)",
    )
}

fn non_negative_finite(v: f64) -> Result<(), String> {
    check(v, v >= 0.0 && v.is_finite(), "a finite number ≥ 0")
}

fn finite(v: f64) -> Result<(), String> {
    check(v, v.is_finite(), "a finite number")
}

/// Gates and bounds: positive, `inf` allowed (none).
fn positive_or_inf(v: f64) -> Result<(), String> {
    check(v, v > 0.0, "a positive number (> 0, or inf for none)")
}

/// Checks every given value with `rule`, naming the element of a list.
fn check_values(v: &Values, rule: fn(f64) -> Result<(), String>) -> Result<(), String> {
    match v {
        Values::One(x) => rule(*x),
        Values::Many(xs) => xs
            .iter()
            .enumerate()
            .try_for_each(|(i, &x)| rule(x).map_err(|e| format!("element {i} (0-based): {e}"))),
    }
}

/// The quaternion state blocks of `f`.
fn quaternion_blocks(f: &dyn DynFilter) -> Vec<Range> {
    let quats = f.quaternion_blocks().to_vec();
    f.blocks()
        .into_iter()
        .filter(|b| quats.contains(&(b.offset, b.len)))
        .collect()
}

impl RunConfig {
    /// Parses the TOML text of a config; errors located (line:column: key: reason).
    pub fn parse(text: &str) -> Result<Self, ConfigError> {
        let doc = toml::de::DeTable::parse(text).map_err(|e| toml_error(&e, None, text))?;
        let positions = Positions::new(text, doc.get_ref());
        let mut cfg: RunConfig =
            toml::from_str(text).map_err(|e| toml_error(&e, Some(&positions), text))?;
        cfg.positions = positions;
        Ok(cfg)
    }

    /// Reads and parses a config file; errors as `file:line:column: key: reason`. A
    /// config is a few hundred bytes: reading stops past [`MAX_CONFIG_BYTES`] (a device
    /// or a huge file is refused, not read whole).
    pub fn load(file: &std::path::Path) -> Result<Self, String> {
        use std::io::Read;
        let at = |e: &dyn fmt::Display| format!("{}: {e}", file.display());
        let mut bytes = Vec::new();
        std::fs::File::open(file)
            .and_then(|f| f.take(MAX_CONFIG_BYTES + 1).read_to_end(&mut bytes))
            .map_err(|e| at(&e))?;
        if bytes.len() as u64 > MAX_CONFIG_BYTES {
            return Err(at(&format!(
                "more than {MAX_CONFIG_BYTES} bytes: expected a run config of a few lines of TOML"
            )));
        }
        let text = String::from_utf8(bytes).map_err(|e| {
            let head = &e.as_bytes()[..e.utf8_error().valid_up_to()];
            let line = head.iter().filter(|&&b| b == b'\n').count() + 1;
            format!(
                "{}:{line}: not UTF-8 text: expected a TOML file",
                file.display()
            )
        })?;
        Self::parse(&text).map_err(|e| e.in_file(file))
    }

    /// [`RunConfig::parse`] with the error as text.
    pub fn from_toml(text: &str) -> Result<Self, String> {
        Self::parse(text).map_err(String::from)
    }

    /// An error in the value of key `key` (located when the config came from text).
    fn error(&self, key: String, reason: impl Into<String>) -> ConfigError {
        self.error_at(key, reason, false)
    }

    /// An error in the name of key `key` (an unknown parameter, state, measurement).
    fn name_error(&self, key: String, reason: impl Into<String>) -> ConfigError {
        self.error_at(key, reason, true)
    }

    fn error_at(&self, key: String, reason: impl Into<String>, at_key: bool) -> ConfigError {
        let (line, column) = self.positions.of(&key, at_key);
        ConfigError {
            line,
            column,
            key,
            reason: reason.into(),
        }
    }

    /// Applies the overrides to `f`, a filter of `crate::filter::by_name` (its shipped
    /// spec's period, delays and compass references: [`SpecInfo::for_filter`]), checked,
    /// and returns the run's [`Plan`].
    pub fn apply(&self, f: &mut dyn DynFilter) -> Result<Plan, ConfigError> {
        let info = SpecInfo::for_filter(f);
        self.apply_with(f, &info)
    }

    /// Applies the overrides to `f`, built from a spec with `info`, checked, and returns
    /// the run's [`Plan`].
    pub fn apply_with(&self, f: &mut dyn DynFilter, info: &SpecInfo) -> Result<Plan, ConfigError> {
        self.apply_params(f)?;
        self.apply_init(f)?;
        self.apply_init_var(f)?;
        for (i, sel) in self.disable.iter().enumerate() {
            for r in self.rows(f, sel, format!("disable[{i}]"))? {
                f.set_row_enabled(r, false);
            }
        }
        for (k, sel) in self.inhibit.iter().enumerate() {
            for i in self.states(f, sel, format!("inhibit[{k}]"))? {
                f.set_inhibited(i, true);
            }
        }
        let mut plan = Plan::for_spec(f, info);
        plan.tick = self.tick.clone();
        plan.timing = self.timing;
        if let Some(g) = self.max_gap {
            let ok = g > 0.0 && g <= MAX_GAP_LIMIT;
            check(g, ok, &format!("a time in (0, {MAX_GAP_LIMIT}] s"))
                .map_err(|e| self.error("max_gap".into(), e))?;
            plan.max_gap = g;
        }
        if let Some(t) = self.gate_timeout {
            positive_or_inf(t).map_err(|e| self.error("gate_timeout".into(), e))?;
            plan.gate_timeout = t;
        }
        self.apply_bounds(f, &mut plan)?;
        self.apply_schedule(f, &mut plan)?;
        self.apply_imu(f, &mut plan)?;
        self.apply_delays(f, &mut plan)?;
        self.apply_feed(f, &mut plan)?;
        if let Some(a) = &self.align {
            a.check(f)
                .map_err(|(key, reason)| self.error(format!("align.{key}"), reason))?;
            plan.align = Some(a.clone());
        }
        Ok(plan)
    }

    /// `imu`, `imu_period`, `imu_sensors`.
    fn apply_imu(&self, f: &dyn DynFilter, plan: &mut Plan) -> Result<(), ConfigError> {
        if let Some(p) = self.imu_period {
            let ok = p > 0.0 && p <= MAX_IMU_PERIOD;
            check(p, ok, &format!("a period in (0, {MAX_IMU_PERIOD}] s"))
                .map_err(|e| self.error("imu_period".into(), e))?;
        }
        let tick = self.tick.as_deref();
        if let Some(list) = &self.imu_sensors {
            let known = |s: &str| {
                DEFAULT_IMU.contains(&s)
                    || tick == Some(s)
                    || f.measurements().iter().any(|m| m.name == s)
                    || f.inputs().iter().any(|i| i.name == s)
            };
            if let Some((i, s)) = list.iter().enumerate().find(|(_, s)| !known(s)) {
                return Err(self.name_error(
                    format!("imu_sensors[{i}]"),
                    format!(
                        "`{s}` is neither a measurement nor an input of `{}`, nor the tick \
                         sensor",
                        f.name()
                    ),
                ));
            }
        }
        let period = self.imu_period.or(plan.imu.as_ref().map(|a| a.period));
        let mode = self.imu.unwrap_or(ImuMode::Scale);
        plan.imu = match (mode, period) {
            (ImuMode::PerSample, _) => None,
            (_, None) if self.imu.is_some() => {
                return Err(self.error(
                    "imu".into(),
                    "the spec's period is unknown for this filter: give `imu_period`",
                ))
            }
            (_, None) => None,
            (mode, Some(period)) => {
                let mut sensors = self
                    .imu_sensors
                    .clone()
                    .unwrap_or_else(|| DEFAULT_IMU.map(str::to_owned).to_vec());
                if let (Some(t), None) = (tick, &self.imu_sensors) {
                    if !sensors.iter().any(|s| s == t) {
                        sensors.push(t.to_owned());
                    }
                }
                Some(Imu {
                    mode,
                    period,
                    sensors,
                })
            }
        };
        Ok(())
    }

    /// `[feed]`: per measurement, the log sensor that feeds it.
    fn apply_feed(&self, f: &dyn DynFilter, plan: &mut Plan) -> Result<(), ConfigError> {
        let meas = f.measurements();
        for (m, sensor) in &self.feed {
            let key = format!("feed.{m}");
            let k = self.measurement_index(f, &meas, m, &key)?;
            if sensor.trim().is_empty() {
                return Err(self.error(key, "an empty name: expected a sensor of the log"));
            }
            if let Some(slot) = plan.feed.get_mut(k) {
                *slot = Some(sensor.clone());
            }
        }
        Ok(())
    }

    /// `[delay]`: per measurement, seconds in [0, MAX_DELAY]; a delayed measurement is
    /// neither averaged nor the tick sensor.
    fn apply_delays(&self, f: &dyn DynFilter, plan: &mut Plan) -> Result<(), ConfigError> {
        let meas = f.measurements();
        for (m, &d) in &self.delay {
            let key = format!("delay.{m}");
            check(
                d,
                (0.0..=MAX_DELAY).contains(&d),
                &format!("a delay in [0, {MAX_DELAY}] s"),
            )
            .map_err(|e| self.error(key.clone(), e))?;
            let k = self.measurement_index(f, &meas, m, &key)?;
            if let Some(slot) = plan.delays.get_mut(k) {
                *slot = d;
            }
        }
        for (m, &d) in meas.iter().zip(&plan.delays) {
            let averaged = plan
                .imu
                .as_ref()
                .is_some_and(|a| a.mode == ImuMode::Average && a.sensors.contains(&m.name));
            let tick = self.tick.as_deref() == Some(m.name.as_str());
            if d > 0.0 && (averaged || tick) {
                let what = if tick {
                    "the tick sensor"
                } else {
                    "averaged to the period"
                };
                return Err(self.error(
                    format!("delay.{}", m.name),
                    format!(
                        "`{}` is {what}: a delayed measurement is fused at its own time, \
                         one sample at a time (remove it from `imu_sensors`, or set its \
                         delay to 0)",
                        m.name
                    ),
                ));
            }
        }
        Ok(())
    }

    fn apply_params(&self, f: &mut dyn DynFilter) -> Result<(), ConfigError> {
        let name = f.name().to_owned();
        let known = f.param_fields().join(", ");
        for (field, v) in &self.params {
            let key = format!("params.{field}");
            let rule = match param_kind(f, field) {
                ParamKind::NoiseDensity => non_negative_finite,
                ParamKind::Variance => positive_finite,
                ParamKind::Gate | ParamKind::Ceiling => positive_or_inf,
                ParamKind::Floor => non_negative_finite,
                ParamKind::Spec => finite,
            };
            let slot = f.param_mut(field).ok_or_else(|| {
                self.name_error(
                    key.clone(),
                    format!("`{name}` has no such parameter (known: {known})"),
                )
            })?;
            let mut vals = vec![0.0; slot.len()];
            check_values(v, rule)
                .and_then(|()| v.fill(&mut vals))
                .map_err(|e| self.error(key.clone(), e))?;
            slot.copy_from_slice(&vals);
        }
        for (m, &gamma) in &self.gate {
            let key = format!("gate.{m}");
            positive_or_inf(gamma).map_err(|e| self.error(key.clone(), e))?;
            let slot = f.param_mut(&format!("gate_{m}")).ok_or_else(|| {
                self.name_error(key.clone(), format!("`{name}` has no measurement `{m}`"))
            })?;
            slot.iter_mut().for_each(|s| *s = gamma);
        }
        Ok(())
    }

    fn apply_init(&self, f: &mut dyn DynFilter) -> Result<(), ConfigError> {
        for (sel, v) in &self.init {
            let key = format!("init.{sel}");
            let idx = self.states(f, sel, key.clone())?;
            let mut vals = vec![0.0; idx.len()];
            check_values(v, finite)
                .and_then(|()| v.fill(&mut vals))
                .map_err(|e| self.error(key.clone(), e))?;
            for (i, val) in idx.into_iter().zip(vals) {
                if let Some(x) = f.state_mut().get_mut(i) {
                    *x = val;
                }
            }
        }
        for q in quaternion_blocks(f) {
            let key = self
                .init
                .keys()
                .rev()
                .find(|sel| sel.as_str() == q.name || sel.starts_with(&format!("{}_", q.name)))
                .map_or_else(|| format!("init.{}", q.name), |s| format!("init.{s}"));
            let x = f.state_mut();
            let Some(block) = x.get_mut(q.offset..q.offset + q.len) else {
                continue;
            };
            // Scaled by the largest element, so that huge finite values do not overflow.
            let scale = block.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            let norm = scale
                * block
                    .iter()
                    .map(|v| (v / scale).powi(2))
                    .sum::<f64>()
                    .sqrt();
            if !(norm > 0.0 && norm.is_finite()) {
                return Err(self.error(
                    key,
                    format!(
                        "the quaternion `{}` would be [{}]: expected a non-zero \
                         quaternion (scalar first, e.g. [1, 0, 0, 0]; it is normalised)",
                        q.name,
                        block.iter().map(|&v| num(v)).collect::<Vec<_>>().join(", ")
                    ),
                ));
            }
            block.iter_mut().for_each(|v| *v /= norm);
        }
        Ok(())
    }

    fn apply_init_var(&self, f: &mut dyn DynFilter) -> Result<(), ConfigError> {
        if self.init_var.is_empty() {
            return Ok(());
        }
        let mut diag: Vec<f64> = (0..f.state_names().len()).map(|i| f.variance(i)).collect();
        for (sel, v) in &self.init_var {
            let key = format!("init_var.{sel}");
            let idx = self.states(f, sel, key.clone())?;
            let mut vals = vec![0.0; idx.len()];
            check_values(v, positive_finite)
                .and_then(|()| v.fill(&mut vals))
                .map_err(|e| self.error(key.clone(), e))?;
            for (i, val) in idx.into_iter().zip(vals) {
                if let Some(d) = diag.get_mut(i) {
                    *d = val;
                }
            }
        }
        f.set_diagonal_covariance(&diag);
        Ok(())
    }

    /// The index of measurement `m` of `f` (`meas`, its measurements), or an error at `key`
    /// naming the known ones.
    fn measurement_index(
        &self,
        f: &dyn DynFilter,
        meas: &[Range],
        m: &str,
        key: &str,
    ) -> Result<usize, ConfigError> {
        meas.iter().position(|r| r.name == m).ok_or_else(|| {
            let names: Vec<&str> = meas.iter().map(|r| r.name.as_str()).collect();
            self.name_error(
                key.to_owned(),
                format!(
                    "`{}` has no measurement `{m}` (known: {})",
                    f.name(),
                    names.join(", ")
                ),
            )
        })
    }

    fn apply_bounds(&self, f: &dyn DynFilter, plan: &mut Plan) -> Result<(), ConfigError> {
        let meas = f.measurements();
        for (m, &b) in &self.bound {
            let key = format!("bound.{m}");
            positive_or_inf(b).map_err(|e| self.error(key.clone(), e))?;
            let k = self.measurement_index(f, &meas, m, &key)?;
            if let Some(slot) = plan.bounds.get_mut(k) {
                *slot = b;
            }
        }
        Ok(())
    }

    fn apply_schedule(&self, f: &dyn DynFilter, plan: &mut Plan) -> Result<(), ConfigError> {
        for (sel, e) in &self.schedule {
            if e.every == 0 {
                return Err(self.error(
                    format!("schedule.{sel}.every"),
                    "0 is not a decimation: expected every ≥ 1 (1 fuses every tick)",
                ));
            }
            for r in self.rows(f, sel, format!("schedule.{sel}"))? {
                if let Some(s) = plan.schedule.get_mut(r) {
                    *s = *e;
                }
            }
        }
        Ok(())
    }

    fn states(&self, f: &dyn DynFilter, sel: &str, key: String) -> Result<Vec<usize>, ConfigError> {
        select_states(f, sel).ok_or_else(|| {
            let blocks: Vec<String> = f.blocks().into_iter().map(|b| b.name).collect();
            self.name_error(
                key,
                format!(
                    "`{}` has no state block or element `{sel}` (blocks: {})",
                    f.name(),
                    blocks.join(", ")
                ),
            )
        })
    }

    fn rows(&self, f: &dyn DynFilter, sel: &str, key: String) -> Result<Vec<usize>, ConfigError> {
        select_rows(f, sel).ok_or_else(|| {
            let meas: Vec<String> = f.measurements().into_iter().map(|m| m.name).collect();
            self.name_error(
                key,
                format!(
                    "`{}` has no measurement or row `{sel}` (measurements: {})",
                    f.name(),
                    meas.join(", ")
                ),
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::by_name;

    /// Parses and applies `text` to the tracking filter.
    fn outcome(text: &str) -> Result<Plan, ConfigError> {
        let cfg = RunConfig::parse(text)?;
        let mut f = by_name("tracking").expect("tracking");
        cfg.apply(&mut *f)
    }

    #[test]
    fn every_error_is_located_by_line_column_and_key() {
        // (config, line, column, key, part of the reason)
        let cases: &[(&str, usize, usize, &str, &str)] = &[
            ("[init_var]\nb_g = -1", 2, 7, "init_var.b_g", "positive"),
            (
                "[init_var]\nb_g = [1, 0, 1]",
                2,
                7,
                "init_var.b_g",
                "element 1",
            ),
            ("[params]\nr_mag = 0", 2, 9, "params.r_mag", "positive"),
            ("[params]\nq_b_g = -1e-9", 2, 9, "params.q_b_g", "≥ 0"),
            ("[params]\ng0 = nan", 2, 6, "params.g0", "finite"),
            (
                "[params]\nm_ned = [1, inf, 0]",
                2,
                9,
                "params.m_ned",
                "finite",
            ),
            (
                "[params]\ngate_mag = nan",
                2,
                12,
                "params.gate_mag",
                "positive",
            ),
            (
                "[params]\nS_a = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]",
                2,
                8,
                "params.S_a[0]",
                "nested list",
            ),
            (
                "[init]\nq = [0, 0, 0, 0]",
                2,
                5,
                "init.q",
                "non-zero quaternion",
            ),
            ("[init]\nq_0 = 0.0", 2, 7, "init.q_0", "non-zero quaternion"),
            ("[init]\nq = [nan, 0, 0, 1]", 2, 5, "init.q", "finite"),
            ("[init]\nw = [1, 2, nan]", 2, 5, "init.w", "finite"),
            ("[gate]\nmag = nan", 2, 7, "gate.mag", "positive"),
            ("[gate]\nmag = -1", 2, 7, "gate.mag", "positive"),
            (
                "[schedule]\naccel_x = { every = 0 }",
                2,
                21,
                "schedule.accel_x.every",
                "every ≥ 1",
            ),
            (
                "[schedule]\naccel_x = { every = -1 }",
                2,
                21,
                "schedule.accel_x.every",
                "u32",
            ),
            (
                "[schedule]\nsonar = { every = 2 }",
                2,
                1,
                "schedule.sonar",
                "sonar",
            ),
            (
                "[schedule]\nmag = [0, 0]",
                2,
                7,
                "schedule.mag.every",
                "every ≥ 1",
            ),
            ("max_gap = 0", 1, 11, "max_gap", "(0, 60]"),
            ("gate_timeout = 0", 1, 16, "gate_timeout", "positive"),
            ("gate_timeout = nan", 1, 16, "gate_timeout", "positive"),
            ("max_gap = 1e300", 1, 11, "max_gap", "1e300 is not"),
            ("[bound]\ngyro = nan", 2, 8, "bound.gyro", "positive"),
            ("[bound]\nsonar = 3", 2, 1, "bound.sonar", "no measurement"),
            ("[init]\nzz = 3", 2, 1, "init.zz", "no state block"),
            ("inhibit = [\"b_g\", \"zz\"]", 1, 19, "inhibit[1]", "zz"),
            ("disable = [\"sonar\"]", 1, 12, "disable[0]", "sonar"),
            (
                "[params]\nm_ned = [1, \"a\", 3]",
                2,
                13,
                "params.m_ned[1]",
                "expected a number",
            ),
            ("tick = 3", 1, 8, "tick", "expected a string"),
            ("\n\nunknown = 1", 3, 1, "unknown", "unknown field"),
            ("[params\n", 1, 8, "", "expected `]`"),
            (
                "[params]\nnope = 1",
                2,
                1,
                "params.nope",
                "no such parameter",
            ),
            (
                "[delay]\ngps_pos = -1",
                2,
                11,
                "delay.gps_pos",
                "a delay in [0, 5] s",
            ),
            (
                "[delay]\ngps_pos = 6",
                2,
                11,
                "delay.gps_pos",
                "a delay in [0, 5] s",
            ),
            (
                "[delay]\nsonar = 0.1",
                2,
                1,
                "delay.sonar",
                "no measurement",
            ),
            (
                "imu = \"average\"\n[delay]\naccel = 0.1",
                3,
                9,
                "delay.accel",
                "averaged to the period",
            ),
            (
                "tick = \"gyro\"\n[delay]\ngyro = 0.1",
                3,
                8,
                "delay.gyro",
                "the tick sensor",
            ),
            ("imu = \"fast\"", 1, 7, "imu", "unknown variant"),
            ("imu_period = 0", 1, 14, "imu_period", "(0, 1]"),
            (
                "imu_sensors = [\"gyro\", \"sonar\"]",
                1,
                24,
                "imu_sensors[1]",
                "neither a measurement",
            ),
            (
                "[feed]\nsonar = \"gps\"",
                2,
                1,
                "feed.sonar",
                "no measurement",
            ),
            ("[feed]\ngps_pos = \" \"", 2, 11, "feed.gps_pos", "empty"),
        ];
        for &(text, line, column, key, reason) in cases {
            let e = outcome(text).expect_err(text);
            assert_eq!(
                (e.line, e.column, e.key.as_str()),
                (line, column, key),
                "{text:?}: {e}"
            );
            assert!(e.reason.contains(reason), "{text:?}: {e}");
            assert!(!e.reason.contains("untagged"), "{text:?}: {e}");
        }
    }

    #[test]
    fn quaternions_are_normalised_and_inf_means_no_gate_or_bound() {
        let cfg =
            RunConfig::parse("[init]\nq = [2, 0, 0, 0]\n[gate]\nmag = inf\n[bound]\ngyro = inf")
                .expect("parses");
        let mut f = by_name("tracking").expect("tracking");
        let plan = cfg.apply(&mut *f).expect("applies");
        assert_eq!(&f.state()[9..13], &[1.0, 0.0, 0.0, 0.0]);
        assert_eq!(plan.bounds[0], f64::INFINITY);
        assert_eq!(plan.bounds[2], default_bound("mag"));
        assert_eq!(plan.max_gap, DEFAULT_MAX_GAP);
        let e = ConfigError {
            line: 2,
            column: 7,
            key: "gate.mag".into(),
            reason: "bad".into(),
        };
        assert_eq!(
            e.in_file(std::path::Path::new("run.toml")),
            "run.toml:2:7: gate.mag: bad"
        );
    }
}
