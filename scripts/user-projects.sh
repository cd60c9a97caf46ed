#!/usr/bin/env bash
# User projects, made and built as a user would: `estc new` scaffolds a host project and a
# firmware project in a temporary directory, each is built and run (the firmware under
# QEMU), the host project's spec gets a barometer whose update main.rs then calls, and a
# broken spec must fail the build with its diagnostic; then the checked-in examples
# (examples/) are built and run. Part of scripts/test.sh.
#
# One CARGO_TARGET_DIR for every project: the build API's dependencies are compiled once.
# Everything builds in debug (the firmware too: its build scripts then share those
# dependencies, and its debug image runs in about a second under QEMU).
# Usage: bash scripts/user-projects.sh
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$PWD

# The estc binary `cargo test --workspace` built for its own tests (no other build of the
# workspace).
cargo build --quiet --profile test -p estc
estc=$repo/target/debug/estc

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export CARGO_TARGET_DIR=$work/target

fail() {
  echo "user-projects: $*" >&2
  exit 1
}

# Runs a command, then prints how long it took: `timed LABEL COMMAND…`.
timed() {
  local label=$1 start=$SECONDS
  shift
  "$@"
  echo "   $label: $((SECONDS - start)) s"
}

# `cargo run` in a project, its output also kept in $work/out; a hanging QEMU fails too.
run_project() {
  (cd "$1" && timeout 600 cargo run --quiet "${@:2}") | tee "$work/out"
}

# The attitude error printed by a project (in degrees) must be below $2.
check_attitude() {
  local error
  error=$(sed -n 's/^attitude error: \([0-9.]*\).*/\1/p' "$work/out")
  [ -n "$error" ] || fail "$1: no attitude error in its output"
  awk -v e="$error" -v max="$2" 'BEGIN { exit !(e < max) }' ||
    fail "$1: attitude error $error° (expected below $2°)"
}

echo "-- estc new demo (host): clean build and run"
(cd "$work" && "$estc" new demo)
timed "clean build" bash -c "cd '$work/demo' && cargo build --quiet"
run_project "$work/demo"
check_attitude demo 3

echo "-- demo: a barometer added to the spec, called from main.rs"
cat >>"$work/demo/filters/demo.est" <<'EOF'

/// Barometric altitude [m]: up, so minus the NED z.
measurement baro: scalar {
    model = -r[2];
    variance = 0.25;
}
EOF
gps='rejected += count_rejected(filter.update_gps_vel(vector(body.gps_vel())));'
grep -q "$gps" "$work/demo/src/main.rs" || fail "demo: the GPS update to add the barometer after is gone"
sed -i "s|^\( *\)$gps|&\n\1rejected += usize::from(filter.update_baro(0.0).is_err());|" \
  "$work/demo/src/main.rs"
timed "rebuild after the spec edit" bash -c "cd '$work/demo' && cargo build --quiet"
grep -q 'pub fn update_baro(&mut self, y: Scalar)' "$CARGO_TARGET_DIR"/debug/build/demo-*/out/demo.rs ||
  fail "demo: no update_baro in the generated module"
run_project "$work/demo"
check_attitude demo 3

echo "-- demo: a spec error fails the build with its diagnostic"
sed -i 's/model = -r\[2\];/model = -r[7];/' "$work/demo/filters/demo.est"
if (cd "$work/demo" && cargo build --quiet) 2>"$work/err"; then
  fail "demo: a spec indexing r[7] built"
fi
grep -q 'demo\.est:[0-9]' "$work/err" || {
  cat "$work/err" >&2
  fail "demo: the build error does not locate the spec error"
}

echo "-- estc new demo-fw --firmware: build, run under QEMU"
(cd "$work" && "$estc" new demo-fw --firmware)
timed "build" bash -c "cd '$work/demo-fw' && cargo build --quiet"
run_project "$work/demo-fw"
grep -qx ok "$work/out" || fail "demo-fw: no ok"

echo "-- examples/host-tracking, examples/firmware-tracking: run, fmt, clippy"
run_project examples/host-tracking
check_attitude host-tracking 3
run_project examples/firmware-tracking
grep -qx ok "$work/out" || fail "firmware-tracking: no ok"
# Outside the workspace, so not in scripts/test.sh's own fmt and clippy runs.
for example in examples/host-tracking examples/firmware-tracking; do
  (cd "$example" && cargo fmt --check && cargo clippy --quiet --all-targets -- -D warnings)
done
echo "-- user projects passed"
