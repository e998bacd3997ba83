#!/usr/bin/env bash
# Fails when a crate depends (directly or transitively) on something its layer forbids:
# hsi-core never on rendering, ONNX or physics; only hsi-viewer on wgpu/egui.
set -euo pipefail
cd "$(dirname "$0")/.."

forbidden_in_core='^(wgpu|wgpu-core|wgpu-hal|egui|eframe|egui-wgpu|egui-winit|winit|ort|ort-sys|tract-onnx|rapier3d|parry3d)$'
forbidden_outside_viewer='^(wgpu|wgpu-core|egui|eframe|egui-wgpu|egui-winit|winit)$'

deps_of() {
  local out
  out=$(cargo tree --locked -p "$1" -e normal,build --prefix none --format '{p}')
  [ -n "$out" ] || { echo "layering: cargo tree printed nothing for $1" >&2; exit 1; }
  echo "$out" | awk '{print $1}' | sort -u
}

status=0
core_deps=$(deps_of hsi-core)
bad=$(echo "$core_deps" | grep -E "$forbidden_in_core" || true)
if [ -n "$bad" ]; then
  echo "layering: hsi-core must not depend on: $(echo $bad)"; status=1
fi
for crate in hsi-onnx hsi-sdf hsi-navmesh hsi-motionnet hsi-physics-policy hsi-fitting hsi-cli; do
  crate_deps=$(deps_of "$crate")
  bad=$(echo "$crate_deps" | grep -E "$forbidden_outside_viewer" || true)
  if [ -n "$bad" ]; then
    echo "layering: $crate must not depend on rendering crates: $(echo $bad)"; status=1
  fi
done
[ "$status" -eq 0 ] && echo "layering: ok (hsi-core has no rendering, ONNX or physics dependency)"
exit "$status"
