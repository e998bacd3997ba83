#!/usr/bin/env bash
# Regenerates the pictures in docs/img from the code (no GPU needed).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -p hsi-cli
hsi=target/release/hsi
$hsi scene plan --view iso --pixels-per-m 110 -o docs/img/default_living_iso.png
$hsi scene plan --view top --pixels-per-m 60 -o docs/img/default_living_top.png
tmp=$(mktemp -d)
for kind in living bedroom office cluttered; do
  $hsi scene gen --kind "$kind" --seed 7 -o "$tmp/$kind.json"
  $hsi scene plan --view iso --pixels-per-m 60 "$tmp/$kind.json" -o "docs/img/${kind}_7_iso.png"
done
$hsi scene gen --kind default -o "$tmp/default.json"
$hsi sdf bake "$tmp/default.json" --dim 192 -o "$tmp/default.sdf"
$hsi sdf slice "$tmp/default.sdf" --axis y --at 0.25 --pixels-per-m 70 -o docs/img/default_living_sdf_y0.25.png
rm -rf "$tmp"
echo "pictures written to docs/img"
