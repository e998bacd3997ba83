#!/usr/bin/env bash
# Validates `.glb` files written by `hsi scene export` with the Khronos glTF validator (npm
# package gltf-validator, installed into a temporary folder). Skips with a reason without npm.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v npm >/dev/null || ! command -v node >/dev/null; then
  echo "SKIP: glTF validation needs node and npm"; exit 0
fi
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
(cd "$work" && npm install --silent --no-audit --no-fund gltf-validator@2.0.0-dev.3.10 >/dev/null) || {
  echo "SKIP: could not install gltf-validator from the npm registry"; exit 0; }
cargo build --locked -q -p hsi-cli
for kind in default living bedroom office cluttered; do
  target/debug/hsi scene gen --kind "$kind" --seed 3 -o "$work/$kind.glb" 2>/dev/null
done
cat > "$work/validate.js" <<'JS'
const v = require('gltf-validator');
const fs = require('fs');
let failed = 0;
(async () => {
  for (const f of process.argv.slice(2)) {
    const r = await v.validateBytes(new Uint8Array(fs.readFileSync(f)));
    const i = r.issues;
    console.log(`${f.split('/').pop()}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos`);
    for (const m of i.messages.slice(0, 5)) console.log(`  ${m.code}: ${m.message} (${m.pointer || ''})`);
    if (i.numErrors > 0 || i.numWarnings > 0) failed = 1;
  }
  process.exit(failed);
})();
JS
(cd "$work" && node validate.js "$work"/*.glb)
