#!/usr/bin/env bash
# wasm-bindgen tests of the browser session in headless Chromium (and Firefox
# when geckodriver is installed; the page build's wasm-release profile, sharing its artifacts): CPU and WebGPU (SwiftShader) against the native golden run.
set -euo pipefail
cd "$(dirname "$0")/.."
export WASM_BINDGEN_TEST_TIMEOUT=${WASM_BINDGEN_TEST_TIMEOUT:-900}
export WASM_BINDGEN_TEST_WEBDRIVER_JSON="$PWD/crates/smg-wasm/webdriver.json"
if command -v chromedriver >/dev/null; then
  CHROMEDRIVER=$(command -v chromedriver) cargo test --locked --profile wasm-release --target wasm32-unknown-unknown --target-dir target/wasm -p smg-wasm --test web -- --nocapture
else
  echo "chromedriver not found (apt-get install chromium chromium-driver)"; exit 1
fi
if command -v geckodriver >/dev/null && command -v firefox-esr >/dev/null; then
  GECKODRIVER=$(command -v geckodriver) cargo test --locked --profile wasm-release --target wasm32-unknown-unknown --target-dir target/wasm -p smg-wasm --test web -- --nocapture
else
  echo "note: geckodriver/firefox-esr not installed; Firefox run skipped"
fi
