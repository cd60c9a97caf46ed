#!/usr/bin/env bash
# Packaging check of the public crates (issue 12): each packages without a warning about
# missing metadata (description, licence, repository, readme), with versioned path
# dependencies (cargo refuses to package a path dependency without a version), and its
# package holds its README, both licence texts and nothing from the build directory.
# Usage: bash scripts/package-check.sh   (run by scripts/test.sh)
set -euo pipefail
cd "$(dirname "$0")/.."

crates=(estimator-core estimator-spec estc-codegen estc-build estimator-macros
  estc-generated estimator-runtime estc)
# Each crate's directory (two publish under another name than their directory's).
declare -A dirs=([estimator-core]=estimator-core [estimator-spec]=estimator-spec
  [estc-codegen]=codegen [estc-build]=estc-build [estimator-macros]=estimator-macros
  [estc-generated]=generated [estimator-runtime]=runtime [estc]=estc)
# A published crate must not depend on one that is not.
private=(generated-c estimator-tests firmware-target)

status=0
for crate in "${crates[@]}"; do
  list=$(cargo package --no-verify --allow-dirty --list -p "$crate" 2>/tmp/package-check.err) || {
    echo "package-check: cargo package --list -p $crate failed:" >&2
    cat /tmp/package-check.err >&2
    status=1
    continue
  }
  if grep -q "warning" /tmp/package-check.err; then
    echo "package-check: $crate:" >&2
    cat /tmp/package-check.err >&2
    status=1
  fi
  for file in Cargo.toml README.md LICENSE-MIT LICENSE-APACHE src/lib.rs; do
    [ "$crate" = estc ] && [ "$file" = src/lib.rs ] && file=src/main.rs
    grep -qx "$file" <<<"$list" || { echo "package-check: $crate lacks $file" >&2; status=1; }
  done
  # Every file git tracks in the crate's directory is packaged, but for the crate's own
  # `exclude` (a directory holding a Cargo.toml is silently left out, for one).
  dir=${dirs[$crate]}
  excluded=$(sed -n 's/^exclude = \[\(.*\)\]/\1/p' "$dir/Cargo.toml" | tr -d '" ' | tr ',' '\n')
  while read -r tracked; do
    [ -z "$tracked" ] && continue
    grep -qxF "$tracked" <<<"$list" && continue
    skip=0
    for pattern in $excluded; do
      case "$tracked" in "$pattern"*) skip=1 ;; esac
    done
    [ "$skip" = 1 ] || { echo "package-check: $crate leaves out $tracked" >&2; status=1; }
  done < <(git ls-files "$dir" | sed "s|^$dir/||")
  if grep -E '^(target|\.ci)/' <<<"$list"; then
    echo "package-check: $crate packages build or CI files" >&2
    status=1
  fi
  for dep in "${private[@]}"; do
    if cargo tree -p "$crate" -e normal,build --prefix none 2>/dev/null | grep -q "^$dep "; then
      echo "package-check: $crate depends on the unpublished $dep" >&2
      status=1
    fi
  done
done
# Every crate packaged at once: the versioned path dependencies resolve among them.
cargo package --no-verify --allow-dirty --quiet $(printf -- '-p %s ' "${crates[@]}") \
  2>/tmp/package-check.err || {
  cat /tmp/package-check.err >&2
  status=1
}
[ "$status" = 0 ] && echo "package-check: ${#crates[@]} crates package with their metadata"
exit "$status"
