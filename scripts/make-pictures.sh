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
$hsi navmesh bake "$tmp/default.json" -o "$tmp/default.nav"
$hsi scene plan "$tmp/default.json" --navmesh "$tmp/default.nav" --pixels-per-m 70 \
  --path=-1.5,0,-1:2,0,1.5 --path=2.2,0,-1.8:-2,0,1.8 -o docs/img/default_living_navmesh.png
$hsi body render --parts --pixels-per-m 150 -o docs/img/body_poses.png
dm=${HSI_SHARED_DATA:-../shared/data}/motions/deepmimic
if [ -d "$dm" ]; then
  $hsi motion sheet "$dm/humanoid3d_walk.txt" --frames 5 -o docs/img/deepmimic_walk_sheet.png
  $hsi motion sheet "$dm/humanoid3d_getup_faceup.txt" --frames 5 -o docs/img/deepmimic_getup_sheet.png
  $hsi motion sheet "$dm/../cmu/113_15.bvh" --frames 6 -o docs/img/cmu_sit_sheet.png
  m2m="$dm/../mesh2motion"
  $hsi motion sheet "$m2m/human-base-animations.glb" "$m2m/human-addon-animations.glb" \
    --clip Walk_Loop,Jog_Fwd_Loop,Sitting_Enter,Sleeping --frames 6 -o docs/img/mesh2motion_sheet.png
else
  echo "SKIP motion sheets: $dm not found"
fi
# SAMP: root trajectories of the shipped controller's evaluation (100 trials each).
for task in sit lie locomotion; do
  $hsi eval samp --task "$task" --trials 100 --seed 0 --plot "docs/img/samp_eval_$task.png" >/dev/null
done
rm -rf "$tmp"
echo "pictures written to docs/img"
