#!/usr/bin/env bash
# The project's test command: installs what the tests need beyond cargo, then runs them all.
# Usage: bash scripts/test.sh        (the README's test command; CI runs exactly this)
set -euo pipefail
cd "$(dirname "$0")/.."

# Toolchain pieces: the Cortex-M4F target (generated crate cross-build, firmware), fmt, clippy.
rustup target add thumbv7em-none-eabihf >/dev/null
rustup component add rustfmt clippy >/dev/null 2>&1 || true

# The firmware tests: QEMU (runs the Cortex-M4F image), the ARM binutils (nm, objdump,
# size read its ELF) and arm-none-eabi-gcc (the C filter's firmware builds); the C backend's
# tests: gcc (and cmake for examples/c-tracking); the replay page's browser test
# (scripts/view-check.sh): chromium. Installed once, quietly, only when missing; they
# fail, not skip, in CI.
if ! command -v qemu-system-arm >/dev/null || ! command -v arm-none-eabi-objdump >/dev/null \
  || ! command -v arm-none-eabi-gcc >/dev/null || ! command -v gcc >/dev/null \
  || ! command -v cmake >/dev/null || ! command -v chromium >/dev/null; then
  if command -v apt-get >/dev/null && [ "$(id -u)" = 0 ]; then
    apt-get update -qq >/dev/null
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      qemu-system-arm binutils-arm-none-eabi gcc-arm-none-eabi gcc libc6-dev cmake make \
      chromium >/dev/null
  else
    echo "warning: install qemu-system-arm, gcc-arm-none-eabi, gcc, cmake and chromium for" \
      "the firmware, C and browser tests" >&2
  fi
fi

echo "== format and lints"
cargo fmt --all --check
cargo clippy --workspace --all-targets --quiet -- -D warnings

echo "== host tests"
cargo test --workspace
# The runtime as `estc` builds it by default: without the compiled modules, every
# built-in spec interpreted (the workspace run above has them, the runtime's default).
cargo test --quiet -p estimator-runtime --no-default-features --lib
cargo clippy --quiet -p estimator-runtime --no-default-features --lib -- -D warnings

echo "== packaging and docs of the public crates"
bash scripts/package-check.sh
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --quiet -p estimator-core -p estimator-spec \
  -p estc-codegen -p estc-build -p estimator-macros

echo "== C example (examples/c-tracking: CMake runs estc gen --lang c, gcc builds it)"
cargo build -p estc --quiet
estc_bin="${CARGO_TARGET_DIR:-$PWD/target}/debug/estc"
cmake -S examples/c-tracking -B "${CARGO_TARGET_DIR:-$PWD/target}/c-tracking" \
  -DESTC="$estc_bin" >/dev/null
cmake --build "${CARGO_TARGET_DIR:-$PWD/target}/c-tracking" >/dev/null
"${CARGO_TARGET_DIR:-$PWD/target}/c-tracking/c_tracking"

echo "== the replay page (estc view) in headless chromium"
bash scripts/view-check.sh

echo "== no_std builds for thumbv7em-none-eabihf"
cargo build -p estc-generated --target thumbv7em-none-eabihf --quiet
(cd firmware-target && cargo build --release --quiet)
(cd firmware-target && cargo build --release --quiet --features c-filter)

echo "== user projects: estc new (host, firmware under QEMU), a spec edit, examples/"
bash scripts/user-projects.sh
echo "== all checks passed"
