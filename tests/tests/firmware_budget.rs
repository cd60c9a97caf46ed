//! Budget of the generated tracking filter in the firmware: flash and executed
//! instructions per step may not grow more than 10% above the figures recorded in
//! `tests/firmware-budget.toml`, in every build configuration (the Rust module speed-first
//! opt-level 3 and size-first opt-level "z"; the generated C filter, feature `c-filter`,
//! at arm-none-eabi-gcc `-O2` and `-Os`; the error-state twin `tracking_es` speed-first,
//! feature `error-state`, section `[es-speed]`); and no panic machinery is reachable from
//! the filter code.
//!
//! `FIRMWARE_RECORD=1` (what `scripts/firmware-figures.sh` sets) rewrites the budget file
//! with the current figures and prints the README table instead of checking.
//!
//! Needs `qemu-system-arm`, the ARM binutils and `arm-none-eabi-gcc`: skipped with a
//! message when they are missing on a developer machine, failed when `CI` is set.

mod firmware;

#[path = "../../firmware-target/src/log.rs"]
#[allow(dead_code)]
mod log;
/// The filter `replay.rs` calls (only its list of entry points is used here).
use generated::f32::tracking as filter;
#[path = "../../firmware-target/src/replay.rs"]
#[allow(dead_code)]
mod replay;

use std::sync::OnceLock;

use firmware::elf::is_panic_symbol;
use firmware::figures::{self, Figures, Tools, ENTRY_POINTS};
use firmware::Config;

/// Allowed growth over the recorded figures.
const SLACK: f64 = 1.10;

/// Every configuration, built, read and run once for every test of this file.
fn all_figures() -> Option<&'static [Figures]> {
    static FIGURES: OnceLock<Option<Vec<Figures>>> = OnceLock::new();
    FIGURES
        .get_or_init(|| {
            let tools = Tools::find()?;
            Some(
                Config::ALL
                    .iter()
                    .map(|&c| figures::measure(c, &tools))
                    .collect(),
            )
        })
        .as_deref()
}

fn recording() -> bool {
    std::env::var_os("FIRMWARE_RECORD").is_some_and(|v| v == "1")
}

#[test]
fn flash_and_instructions_stay_within_ten_percent_of_the_recorded_figures() {
    let Some(all) = all_figures() else { return };
    if recording() {
        let path = figures::budget_path();
        std::fs::write(&path, figures::budget_text(all)).expect("budget file is writable");
        println!("recorded {}\n\n{}", path.display(), figures::markdown(all));
        return;
    }
    println!("{}", figures::markdown(all));
    let budget = figures::read_budget();
    let mut failures = Vec::new();
    for f in all {
        let section = budget
            .get(f.config.key())
            .unwrap_or_else(|| panic!("no [{}] in the budget file", f.config.key()));
        for (key, measured) in [
            ("flash_bytes", f.flash_bytes as f64),
            ("imu_step_instructions", f.imu_step_instructions),
            ("mag_step_instructions", f.mag_step_instructions),
        ] {
            let recorded = *section
                .get(key)
                .unwrap_or_else(|| panic!("no {key} in [{}]", f.config.key()))
                as f64;
            if measured > SLACK * recorded {
                failures.push(format!(
                    "[{}] {key}: {measured:.0} > 110% of the recorded {recorded:.0}",
                    f.config.key()
                ));
            } else if measured < recorded / SLACK {
                println!(
                    "[{}] {key}: {measured:.0}, well below the recorded {recorded:.0}: \
                     re-record with `bash scripts/firmware-figures.sh`",
                    f.config.key()
                );
            }
        }
    }
    assert!(failures.is_empty(), "over budget:\n{}", failures.join("\n"));
}

#[test]
fn no_panic_machinery_is_reachable_from_the_filter_code() {
    let Some(all) = all_figures() else { return };
    for f in all {
        let reachable = f.image.reachable(&ENTRY_POINTS);
        for name in &ENTRY_POINTS {
            assert!(
                f.image.functions.contains_key(*name),
                "[{}] `{name}` is not in the image",
                f.config.key()
            );
        }
        let panics: Vec<_> = reachable.iter().filter(|n| is_panic_symbol(n)).collect();
        assert!(
            panics.is_empty(),
            "[{}] the filter code reaches {panics:?}",
            f.config.key()
        );
        // Stronger, and true today: the whole image links no panic machinery at all
        // (the firmware prints integers and hex bits only).
        let linked: Vec<_> = f
            .image
            .symbols
            .iter()
            .filter(|n| is_panic_symbol(n))
            .collect();
        assert!(
            linked.is_empty(),
            "[{}] the image links {linked:?}",
            f.config.key()
        );
    }
}

#[test]
fn every_filter_function_has_a_bounded_stack() {
    let Some(all) = all_figures() else { return };
    for f in all {
        for e in &f.entries {
            // A 19-state filter keeps its state, its 190 covariance entries and their
            // updates in registers and on the stack: a few KB at most, never unbounded.
            assert!(
                e.stack_bytes > 0 && e.stack_bytes < 8 * 1024,
                "[{}] {}: {} bytes of stack",
                f.config.key(),
                e.name,
                e.stack_bytes
            );
        }
    }
}
