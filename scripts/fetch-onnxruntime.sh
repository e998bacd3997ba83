#!/usr/bin/env bash
# Provisions the ONNX Runtime shared library that hsi's `ort` (load-dynamic) loads: takes the
# `onnxruntime` wheel from PyPI (pip download, no install, no CDN) and unpacks
# onnxruntime/capi/libonnxruntime.so.* into the cache folder hsi searches:
#   ${HSI_CACHE_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/hsi}/onnxruntime/<version>/
# Prints the library path. Does nothing when it is already there. ORT_DYLIB_PATH, when set,
# overrides all of this at run time.
set -euo pipefail
version="${HSI_ORT_VERSION:-1.31.1}"
cache="${HSI_CACHE_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/hsi}/onnxruntime/$version"
lib=$(ls "$cache"/libonnxruntime.so.* 2>/dev/null | head -1 || true)
if [ -n "$lib" ]; then echo "$lib"; exit 0; fi
py=$(command -v python3 || command -v python || true)
if [ -z "$py" ] || ! "$py" -m pip --version >/dev/null 2>&1; then
  echo "fetch-onnxruntime: needs python3 with pip to download the onnxruntime wheel from PyPI" >&2
  exit 1
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "fetch-onnxruntime: downloading onnxruntime==$version from PyPI" >&2
if ! "$py" -m pip download --quiet --no-deps --only-binary=:all: "onnxruntime==$version" -d "$tmp" >&2; then
  echo "fetch-onnxruntime: pip could not download onnxruntime==$version (no PyPI access, or no wheel for this platform)" >&2
  exit 1
fi
wheel=$(ls "$tmp"/onnxruntime-*.whl | head -1)
mkdir -p "$cache"
"$py" - "$wheel" "$cache" <<'PY'
import os, sys, zipfile
wheel, dest = sys.argv[1], sys.argv[2]
with zipfile.ZipFile(wheel) as z:
    names = [n for n in z.namelist() if n.startswith("onnxruntime/capi/libonnxruntime.so")]
    if not names:
        sys.exit(f"fetch-onnxruntime: {wheel} has no onnxruntime/capi/libonnxruntime.so*")
    for n in names:
        tmp = os.path.join(dest, os.path.basename(n) + ".part")
        with z.open(n) as src, open(tmp, "wb") as out:
            out.write(src.read())
        os.replace(tmp, os.path.join(dest, os.path.basename(n)))
PY
ls "$cache"/libonnxruntime.so.* | head -1
