#!/usr/bin/env bash
# Builds the firmware and runs it under QEMU (mps2-an386, Cortex-M4), printing its
# semihosting report. -icount shift=0 makes QEMU's clock count executed instructions
# (the report's tick figures: one SysTick tick = 40 instructions).
# Usage: bash scripts/firmware-run.sh [release|release-size] [cargo build flags, e.g.
# --features error-state]
set -euo pipefail
cd "$(dirname "$0")/../firmware-target"
profile="${1:-release}"
shift || true
CARGO_TARGET_DIR="$PWD/target" cargo build --quiet --profile "$profile" "$@"
exec timeout 120 qemu-system-arm -machine mps2-an386 -cpu cortex-m4 \
  -semihosting-config enable=on,target=native -nographic -monitor none -serial none \
  -icount shift=0 -kernel "target/thumbv7em-none-eabihf/$profile/firmware-target"
