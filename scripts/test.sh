#!/usr/bin/env bash
# The project's test command: installs what the tests need beyond cargo, then runs them all.
# Usage: bash scripts/test.sh        (the README's test command; CI runs exactly this)
set -euo pipefail
cd "$(dirname "$0")/.."

# Toolchain pieces: the Cortex-M4F target (generated crate cross-build, firmware), fmt, clippy.
rustup target add thumbv7em-none-eabihf >/dev/null
rustup component add rustfmt clippy >/dev/null 2>&1 || true

echo "== format and lints"
cargo fmt --all --check
cargo clippy --workspace --all-targets --quiet -- -D warnings

echo "== host tests"
cargo test --workspace

echo "== no_std builds for thumbv7em-none-eabihf"
cargo build -p generated --target thumbv7em-none-eabihf --quiet
(cd firmware-target && cargo build --release --quiet)
echo "== all checks passed"
