#!/usr/bin/env bash
# Runs every test of the project. Used by CI (.ci/run) and by developers.
set -euo pipefail
cd "$(dirname "$0")/.."
# The style gate: rustfmt (rustfmt.toml) and clippy with every warning an error
# (the workspace's lint set is in Cargo.toml's [workspace.lints]).
cargo fmt --all -- --check
cargo clippy --workspace --all-targets --release --locked -- -D warnings
cargo test --workspace --release --locked
cargo build --release --locked -p smg-cli
# The representation and physics crates must build for the browser.
if rustup target list --installed 2>/dev/null | grep -q wasm32-unknown-unknown; then
  cargo build --release --locked --target wasm32-unknown-unknown -p smg-core -p smg-physics
else
  echo "note: wasm32-unknown-unknown not installed; skipping the wasm build check (rustup target add wasm32-unknown-unknown)"
fi
# A smoke run of the data pipeline through the command line.
tmp=$(mktemp -d)
./target/release/smg data synth --frames 6000 --seed 7 --out "$tmp/smoke.safetensors"
./target/release/smg data stats "$tmp/smoke.safetensors" > "$tmp/stats.md"
grep -q "| all |" "$tmp/stats.md"
./target/release/smg data preview "$tmp/smoke.safetensors" --clip 0 --out "$tmp/clip0.png"
./target/release/smg data import --soccer-x tests/fixtures/soccer_x/good --out "$tmp/imported.safetensors"
if ./target/release/smg data import --soccer-x tests/fixtures/soccer_x/bad --out "$tmp/bad.safetensors" 2>"$tmp/err"; then
  echo "importing the bad fixtures should fail"; exit 1
fi
# A smoke run of training (2 steps each of the paper-sized networks) and its outputs.
./target/release/smg train tgm --steps 2 --data "$tmp/smoke.safetensors" --out "$tmp/w" --checkpoints "$tmp/ck"
./target/release/smg train mdm --steps 2 --data "$tmp/smoke.safetensors" --out "$tmp/w" --checkpoints "$tmp/ck"
for f in tgm.safetensors tgm.manifest.json tgm_loss.svg mdm.safetensors mdm.manifest.json mdm_loss.svg; do
  [ -s "$tmp/w/$f" ] || { echo "training did not write $f"; exit 1; }
done
# A warm start on other data keeps its normalisation, so the continued TGM still pairs with the MDM.
./target/release/smg data synth --frames 6000 --seed 8 --out "$tmp/smoke8.safetensors"
./target/release/smg train tgm --steps 2 --init "$tmp/w/tgm.safetensors" --data "$tmp/smoke8.safetensors" --out "$tmp/w8" --checkpoints "$tmp/ck8"
cp "$tmp/w/mdm.safetensors" "$tmp/w/mdm.manifest.json" "$tmp/w8/"
./target/release/smg rollout --weights "$tmp/w8" --script tests/fixtures/rollout/dribble_turn_shoot.json --seconds 1 --out "$tmp/w8.bvh"
# A rollout with the committed weights: BVH and JSON written, a bad script refused.
./target/release/smg rollout --script tests/fixtures/rollout/dribble_turn_shoot.json --seconds 3 --out "$tmp/r.bvh" --json "$tmp/r.json"
head -1 "$tmp/r.bvh" | grep -q HIERARCHY
grep -q "Frames: 90" "$tmp/r.bvh"
echo '{"events":[{"t":0,"skill":"juggle"}]}' > "$tmp/bad.json"
if ./target/release/smg rollout --script "$tmp/bad.json" --seconds 1 --out "$tmp/bad.bvh" 2>"$tmp/err"; then
  echo "a bad input script should be refused"; exit 1
fi
grep -q juggle "$tmp/err"
# The evaluation, small: every table, the baseline and the classifier on the smoke data.
./target/release/smg eval --quick --data "$tmp/smoke.safetensors" --out "$tmp/results.md" > /dev/null
grep -q "Table 4" "$tmp/results.md"
# Two weight folders clip by clip: the same weights on the same clips and seeds differ by nothing.
./target/release/smg eval --quick --ours-only --against weights --data "$tmp/smoke.safetensors" --out "$tmp/same.md" > /dev/null
grep -q "^| skill accuracy ↑ .*| +0.0 pt (+0.0 … +0.0) | neither |" "$tmp/same.md"
grep -q "^| foot sliding ↓ .*| +0.000 (+0.000 … +0.000) | neither |" "$tmp/same.md"
rm -rf "$tmp"
# The browser: wasm build, wasm-bindgen tests in headless Chromium, the page and its end-to-end tests.
if command -v wasm-bindgen >/dev/null && command -v chromedriver >/dev/null && command -v npm >/dev/null; then
  ./scripts/build-web.sh
  ./scripts/test-wasm.sh
  (cd web && npm run typecheck && npm run test:unit)
  # CI soaks 3 minutes to stay inside its time budget; SOAK_SECONDS=600 runs the full 10-minute soak.
  SOAK_SECONDS=${SOAK_SECONDS:-180} node tests/e2e/playground.mjs
else
  echo "note: wasm-bindgen, chromedriver or npm missing; browser tests skipped (.ci/run installs them)"
  [ -z "${CI:-}" ] || exit 1
fi
echo "all tests passed"
