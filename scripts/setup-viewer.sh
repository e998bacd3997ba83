#!/usr/bin/env bash
# Installs what the viewer needs on a CPU-only Linux machine: Mesa's lavapipe Vulkan driver
# (offscreen renders and tests) and, with --window, Xvfb for windowed runs without a display.
# Does nothing when they are already there. Debian/Ubuntu (apt) only; elsewhere it says what
# to install.
set -euo pipefail
pkgs=(mesa-vulkan-drivers libvulkan1)
if [ "${1:-}" = "--window" ]; then pkgs+=(xvfb xauth); fi
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup-viewer: ${pkgs[*]} already installed"
  exit 0
fi
if ! command -v apt-get >/dev/null; then
  echo "setup-viewer: no apt-get here; install a Vulkan driver (Mesa lavapipe) and libvulkan yourself: ${missing[*]}" >&2
  exit 1
fi
sudo=""
if [ "$(id -u)" != 0 ]; then
  if command -v sudo >/dev/null; then sudo="sudo"; else
    echo "setup-viewer: need root (or sudo) to install ${missing[*]}" >&2; exit 1
  fi
fi
echo "setup-viewer: installing ${missing[*]}"
if ! { $sudo apt-get update -qq && DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"; } >/tmp/hsi-setup-viewer.log 2>&1; then
  echo "setup-viewer: apt-get failed (log: /tmp/hsi-setup-viewer.log)" >&2
  tail -5 /tmp/hsi-setup-viewer.log >&2
  exit 1
fi
echo "setup-viewer: done"
