#!/usr/bin/env bash
# Builds the wasm module (pkg/) and the page (web/dist/), with the committed weights.
set -euo pipefail
cd "$(dirname "$0")/.."
# The wasm-release profile (Cargo.toml): opt-level 3 with whole-program LTO and
# one codegen unit (opt-level "s" is smaller but ~100x slower in Firefox).
cargo build --locked --profile wasm-release --target wasm32-unknown-unknown --target-dir target/wasm -p smg-wasm
wasm-bindgen --target web --remove-name-section --remove-producers-section --out-dir pkg --out-name smg_wasm target/wasm/wasm32-unknown-unknown/wasm-release/smg_wasm.wasm
(cd web && { [ -d node_modules ] || npm ci --no-audit --no-fund; } && npm run build)
mkdir -p web/dist/weights
cp weights/tgm.safetensors weights/mdm.safetensors weights/tgm.manifest.json weights/mdm.manifest.json web/dist/weights/
raw=$(stat -c %s pkg/smg_wasm_bg.wasm); gz=$(gzip -9 -c pkg/smg_wasm_bg.wasm | wc -c)
echo "wasm: $((raw / 1024)) KiB raw, $((gz / 1024)) KiB gzip; static site in web/dist/"
