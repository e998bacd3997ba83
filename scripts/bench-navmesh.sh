#!/usr/bin/env bash
# Navmesh benchmarks: hsi against its in-process baselines (grid A*, brute force), then
# against Recast/Detour (C++) on the same data in one process. Writes docs/bench/navmesh.txt.
# Recast's Rust bindings need libclang; this script installs it from Debian when missing.
set -euo pipefail
cd "$(dirname "$0")/.."
data=${HSI_SHARED_DATA:-../shared/data}
out=docs/bench/navmesh.txt
if ! ls /usr/lib/llvm-*/lib/libclang*.so* >/dev/null 2>&1 && ! ldconfig -p 2>/dev/null | grep -q libclang; then
  echo "libclang not found; installing libclang-dev (needed by recastnavigation-sys' bindgen)" >&2
  if ! { apt-get install -y libclang-dev >/dev/null 2>&1 || sudo apt-get install -y libclang-dev >/dev/null 2>&1; }; then
    echo "error: could not install libclang-dev; install it (apt-get install libclang-dev) and rerun" >&2
    exit 1
  fi
fi
{
  echo "# $(date -u +%Y-%m-%d) on $(nproc) cores: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
  echo "## hsi-navmesh (cargo bench -p hsi-navmesh --bench navmesh)"
  cargo bench -q -p hsi-navmesh --bench navmesh 2>/dev/null
  echo
  echo "## Recast/Detour vs hsi, same process (bench/recast-baseline)"
  cargo build -q --release --manifest-path bench/recast-baseline/Cargo.toml
  bin=bench/recast-baseline/target/release/recast-baseline
  $bin "$data/scenes/recast/dungeon.obj" 0.1 0.4
  $bin "$data/scenes/recast/nav_test.obj" 0.1 0.4
  $bin assets/scenes/default_living.json 0.05 0.3
} | tee "$out"
echo "wrote $out" >&2
