//! The firmware figures of one build configuration: flash and stack from the ELF, executed
//! instructions from a QEMU `-icount` run, and the recorded budget they are held to.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::PathBuf;

use super::elf::Image;
use super::qemu::{self, Output};
use super::{build, repo_root, require_tool, Config};

/// The filter's entry points in the firmware: predict and the five vector updates the
/// replay calls, which reach the fifteen rows. The list is the replay's own (every test
/// binary using this module includes `firmware-target/src/replay.rs` at its root).
pub use crate::replay::FUNCTIONS as ENTRY_POINTS;

/// One entry point.
#[derive(Clone, Debug)]
pub struct EntryFigures {
    pub name: &'static str,
    /// Code bytes of the entry point and of the functions only it reaches.
    pub own_bytes: u64,
    /// Deepest stack of one call, callees included.
    pub stack_bytes: u64,
    /// Mean executed instructions per call (`None`: not called by the replay).
    pub instructions: Option<f64>,
}

/// Everything measured for one configuration.
#[derive(Clone, Debug)]
pub struct Figures {
    pub config: Config,
    pub elf: PathBuf,
    pub image: Image,
    pub output: Output,
    pub entries: Vec<EntryFigures>,
    /// Functions reached from more than one entry point, with their sizes.
    pub shared: BTreeMap<String, u64>,
    /// Code bytes of everything reachable from the entry points (each once).
    pub flash_bytes: u64,
    /// Deepest stack over the entry points.
    pub max_stack_bytes: u64,
    /// Mean executed instructions: predict + the gyro and accelerometer vector updates.
    pub imu_step_instructions: f64,
    /// Mean executed instructions of the magnetometer vector update.
    pub mag_step_instructions: f64,
    /// Mean executed instructions of the two GPS vector updates.
    pub gps_step_instructions: f64,
    /// Measurement overhead included in each timed call (two SysTick reads).
    pub overhead_per_call: f64,
}

/// The binutils and QEMU, or `None` (skip) on a developer machine without them.
pub struct Tools {
    pub qemu: PathBuf,
    pub nm: PathBuf,
    pub objdump: PathBuf,
    pub size: PathBuf,
    /// Builds the C filter's configurations.
    pub gcc: PathBuf,
}

impl Tools {
    pub fn find() -> Option<Tools> {
        Some(Tools {
            qemu: require_tool("qemu-system-arm")?,
            nm: require_tool("arm-none-eabi-nm")?,
            objdump: require_tool("arm-none-eabi-objdump")?,
            size: require_tool("arm-none-eabi-size")?,
            gcc: require_tool("arm-none-eabi-gcc")?,
        })
    }
}

/// Builds `config`, reads its ELF and runs it.
pub fn measure(config: Config, tools: &Tools) -> Figures {
    let elf = build(config);
    let image = Image::load(&tools.nm, &tools.objdump, &tools.size, &elf);
    let output = Output::parse(&qemu::run(&tools.qemu, &elf));
    let reach: Vec<_> = ENTRY_POINTS.iter().map(|e| image.reachable(&[e])).collect();
    let mut roots_of: BTreeMap<&str, usize> = BTreeMap::new();
    for set in &reach {
        for f in set {
            *roots_of.entry(f.as_str()).or_default() += 1;
        }
    }
    let size_of = |f: &str| image.functions.get(f).map_or(0, |f| f.size);
    let entries = ENTRY_POINTS
        .iter()
        .zip(&reach)
        .map(|(&name, set)| EntryFigures {
            name,
            own_bytes: set
                .iter()
                .filter(|f| roots_of.get(f.as_str()) == Some(&1))
                .map(|f| size_of(f))
                .sum(),
            stack_bytes: image.stack_depth(name),
            instructions: output.instructions_per_call(name),
        })
        .collect::<Vec<_>>();
    let shared = roots_of
        .iter()
        .filter(|(_, &n)| n > 1)
        .map(|(f, _)| (f.to_string(), size_of(f)))
        .collect();
    let flash_bytes = image.flash(&ENTRY_POINTS);
    let max_stack_bytes = entries.iter().map(|e| e.stack_bytes).max().unwrap_or(0);
    let k = output.instructions_per_tick() as f64;
    let per_step = |(steps, ticks, _): (u64, u64, u64)| ticks as f64 * k / steps.max(1) as f64;
    Figures {
        config,
        elf,
        imu_step_instructions: output.imu_instructions(),
        mag_step_instructions: output.mag_instructions(),
        gps_step_instructions: per_step(output.gps),
        overhead_per_call: output.overhead_ticks as f64 * k
            / output.overhead_segments.max(1) as f64,
        image,
        output,
        entries,
        shared,
        flash_bytes,
        max_stack_bytes,
    }
}

/// `tests/firmware-budget.toml`.
pub fn budget_path() -> PathBuf {
    repo_root().join("tests/firmware-budget.toml")
}

/// The recorded figures: `[section]` then `key = integer` lines (`#` comments).
pub fn read_budget() -> BTreeMap<String, BTreeMap<String, u64>> {
    let path = budget_path();
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (record it: bash scripts/firmware-figures.sh)",
            path.display()
        )
    });
    let mut out: BTreeMap<String, BTreeMap<String, u64>> = BTreeMap::new();
    let mut section = String::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        if let Some(s) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            section = s.trim().to_string();
            continue;
        }
        let (k, v) = line
            .split_once('=')
            .unwrap_or_else(|| panic!("{}:{}: expected `key = value`", path.display(), n + 1));
        let v: u64 = v
            .trim()
            .replace('_', "")
            .parse()
            .unwrap_or_else(|_| panic!("{}:{}: not an integer", path.display(), n + 1));
        out.entry(section.clone())
            .or_default()
            .insert(k.trim().to_string(), v);
    }
    out
}

/// The budget file's text for `figures` (every configuration).
pub fn budget_text(figures: &[Figures]) -> String {
    let mut s = String::from(
        "# Firmware figures of the generated f32 tracking filter, recorded by\n\
         # `bash scripts/firmware-figures.sh`. tests/tests/firmware_budget.rs fails when a\n\
         # build exceeds one of them by more than 10%. Flash: code bytes reachable from the\n\
         # filter entry points (predict and the 5 vector updates, which reach the 15 rows);\n\
         # c-speed, c-size: the generated C filter (arm-none-eabi-gcc -O2 with the speed\n\
         # flags of firmware-target/build.rs, -Os); es-speed: the error-state twin\n\
         # tracking_es (feature error-state), speed-first;\n\
         # instructions: executed per step under QEMU -icount.\n",
    );
    for f in figures {
        let _ = writeln!(s, "\n[{}]", f.config.key());
        let _ = writeln!(s, "flash_bytes = {}", f.flash_bytes);
        let _ = writeln!(
            s,
            "imu_step_instructions = {}",
            f.imu_step_instructions.round()
        );
        let _ = writeln!(
            s,
            "mag_step_instructions = {}",
            f.mag_step_instructions.round()
        );
    }
    s
}

/// A Markdown report of `figures` (for the README).
pub fn markdown(figures: &[Figures]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| function | {} |",
        figures
            .iter()
            .map(|f| format!(
                "{} bytes | {} stack | {} instr.",
                f.config.key(),
                f.config.key(),
                f.config.key()
            ))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    let _ = writeln!(s, "|---|{}", "---:|".repeat(3 * figures.len()));
    for (i, name) in ENTRY_POINTS.iter().enumerate() {
        let cells: Vec<String> = figures
            .iter()
            .map(|f| {
                let e = &f.entries[i];
                format!(
                    "{} | {} | {}",
                    e.own_bytes,
                    e.stack_bytes,
                    e.instructions.map_or("–".into(), |n| format!("{n:.0}"))
                )
            })
            .collect();
        let _ = writeln!(s, "| `{name}` | {} |", cells.join(" | "));
    }
    for f in figures {
        let _ = writeln!(
            s,
            "\n**{}** ({}): flash {} bytes for predict and the five vector updates with the fifteen rows they reach (shared: {}); \
             deepest stack {} bytes; filter RAM {} bytes; IMU step {:.0} instructions, \
             magnetometer update {:.0}, GPS updates {:.0} (each timed call includes \
             ≈{:.1} instructions of SysTick reads); image text {} bytes.",
            f.config.key(),
            f.config.profile(),
            f.flash_bytes,
            shared_summary(&f.shared),
            f.max_stack_bytes,
            f.output.filter_bytes,
            f.imu_step_instructions,
            f.mag_step_instructions,
            f.gps_step_instructions,
            f.overhead_per_call,
            f.image.sections.0,
        );
    }
    s
}

/// The shared helpers by name and size, with the machine outliner's fragments
/// (`OUTLINED_FUNCTION_N`, size-first builds) summed into one entry.
fn shared_summary(shared: &BTreeMap<String, u64>) -> String {
    let (outlined, named): (Vec<_>, Vec<_>) = shared
        .iter()
        .partition(|(n, _)| n.starts_with("OUTLINED_FUNCTION_"));
    let mut parts: Vec<String> = named
        .iter()
        .map(|(n, b)| format!("`{}` {b}", demangle_short(n)))
        .collect();
    if !outlined.is_empty() {
        let bytes: u64 = outlined.iter().map(|(_, b)| **b).sum();
        parts.push(format!("{} outlined fragments {bytes}", outlined.len()));
    }
    parts.join(", ")
}

/// `_ZN4libm4math4sqrt5sqrtf17h…E` → `libm::math::sqrt::sqrtf` (legacy mangling only;
/// other names are returned as they are).
pub fn demangle_short(name: &str) -> String {
    let Some(mut rest) = name.strip_prefix("_ZN") else {
        return name.to_string();
    };
    let mut parts = Vec::new();
    while let Some(end) = rest.find(|c: char| !c.is_ascii_digit()) {
        let Ok(len) = rest[..end].parse::<usize>() else {
            break;
        };
        let Some(part) = rest.get(end..end + len) else {
            break;
        };
        if part.starts_with('h') && part.len() == 17 {
            break;
        }
        parts.push(part);
        rest = &rest[end + len..];
    }
    parts.join("::")
}
