//! Support for the firmware tests: building `firmware-target/`, running it under QEMU,
//! parsing its semihosting output, and reading its ELF (symbol sizes, disassembly, call
//! graph, stack frames) with the ARM binutils.
//!
//! A missing tool (`qemu-system-arm`, `arm-none-eabi-objdump`, `arm-none-eabi-nm`) skips a
//! test with a message on a developer machine and fails it when `CI` is set: CI installs
//! them (`scripts/test.sh`), so a test there never silently skips.
#![allow(dead_code)]

pub mod elf;
pub mod figures;
pub mod qemu;

use std::path::{Path, PathBuf};
use std::process::Command;

/// The build configurations the figures are reported for: the generated Rust module and
/// the generated C filter (feature `c-filter`, compiled by `arm-none-eabi-gcc`), each
/// speed-first and size-first, and the error-state twin `tracking_es` speed-first (feature
/// `error-state`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Config {
    /// `cargo build --release` (opt-level 3).
    Speed,
    /// `cargo build --profile release-size` (opt-level "z").
    Size,
    /// The C filter at `-O2`, the Rust around it as `Speed`.
    CSpeed,
    /// The C filter at `-Os` with the looped correction, the Rust around it as `Size`.
    CSize,
    /// The error-state twin `tracking_es` in place of `tracking`, built as `Speed`.
    EsSpeed,
}

impl Config {
    pub const ALL: [Config; 5] = [
        Config::Speed,
        Config::Size,
        Config::CSpeed,
        Config::CSize,
        Config::EsSpeed,
    ];

    /// Cargo features of the build: size-first also emits the looped rank-one update.
    pub fn features(self) -> &'static [&'static str] {
        match self {
            Config::Speed => &[],
            Config::Size => &["--features", "size-first"],
            Config::CSpeed => &["--features", "c-filter"],
            Config::CSize => &["--features", "size-first c-filter"],
            Config::EsSpeed => &["--features", "error-state"],
        }
    }

    /// The cargo profile.
    pub fn profile(self) -> &'static str {
        match self {
            Config::Speed | Config::CSpeed | Config::EsSpeed => "release",
            Config::Size | Config::CSize => "release-size",
        }
    }

    /// The section name in `tests/firmware-budget.toml`.
    pub fn key(self) -> &'static str {
        match self {
            Config::Speed => "speed",
            Config::Size => "size",
            Config::CSpeed => "c-speed",
            Config::CSize => "c-size",
            Config::EsSpeed => "es-speed",
        }
    }
}

/// The repository root.
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

/// `firmware-target/`.
pub fn firmware_dir() -> PathBuf {
    repo_root().join("firmware-target")
}

/// True when running in CI (`CI` set to anything but `false`/`0`/empty).
pub fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "false" && v != "0")
}

/// The path of `tool` on `PATH`. `None` (with a message) when it is missing on a developer
/// machine; a panic in CI, where a missing tool is an installation error.
pub fn require_tool(tool: &str) -> Option<PathBuf> {
    let found = std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|dir| dir.join(tool))
            .find(|p| p.is_file())
    });
    if found.is_none() {
        let msg = format!(
            "`{tool}` not found on PATH (Debian: qemu-system-arm, gcc-arm-none-eabi; \
             `bash scripts/test.sh` installs them)"
        );
        assert!(!in_ci(), "{msg}: CI must not skip the firmware tests");
        eprintln!("SKIPPED: {msg}");
    }
    found
}

/// Builds the firmware in `config` and returns its ELF, copied to a name of its own
/// (`firmware-target-<key>`: configurations of one profile share cargo's output path). The
/// firmware has its own target directory (`firmware-target/target`), whatever
/// `CARGO_TARGET_DIR` the tests run with. One build at a time in a test process.
pub fn build(config: Config) -> PathBuf {
    static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _guard = ONE_AT_A_TIME
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let dir = firmware_dir();
    let target_dir = dir.join("target");
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let status = Command::new(cargo)
        .current_dir(&dir)
        .env("CARGO_TARGET_DIR", &target_dir)
        .args(["build", "--quiet", "--profile", config.profile()])
        .args(config.features())
        .status()
        .expect("cargo runs");
    assert!(
        status.success(),
        "building the firmware ({}) failed: {status}",
        config.profile()
    );
    let elf = target_dir
        .join("thumbv7em-none-eabihf")
        .join(config.profile())
        .join("firmware-target");
    assert!(elf.is_file(), "no ELF at {}", elf.display());
    let own = elf.with_file_name(format!("firmware-target-{}", config.key()));
    std::fs::copy(&elf, &own)
        .unwrap_or_else(|e| panic!("copying {} to {}: {e}", elf.display(), own.display()));
    own
}
