#!/usr/bin/env bash
# Re-measures the firmware figures of the generated f32 tracking filter (five build
# configurations: speed-first opt-level 3, size-first opt-level "z", the generated C
# filter at -O2 and -Os, feature c-filter, and the error-state twin tracking_es
# speed-first, feature error-state), rewrites tests/firmware-budget.toml and prints the
# table for the README's "Firmware figures".
# Needs qemu-system-arm and gcc-arm-none-eabi (scripts/test.sh installs them).
# Usage: bash scripts/firmware-figures.sh
set -euo pipefail
cd "$(dirname "$0")/.."
FIRMWARE_RECORD=1 cargo test -p estimator-tests --test firmware_budget \
  flash_and_instructions -- --nocapture
