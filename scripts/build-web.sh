#!/usr/bin/env bash
# Builds the wasm module (pkg/) and the page (web/dist/), with the committed weights.
set -euo pipefail
cd "$(dirname "$0")/.."
# The wasm-release profile (Cargo.toml): opt-level 3 with whole-program LTO and
# one codegen unit (opt-level "s" is smaller but ~100x slower in Firefox).
cargo build --locked --profile wasm-release --target wasm32-unknown-unknown --target-dir target/wasm -p smg-wasm
wasm-bindgen --target web --remove-name-section --remove-producers-section --out-dir pkg --out-name smg_wasm target/wasm/wasm32-unknown-unknown/wasm-release/smg_wasm.wasm
# The threaded CPU build (pkg/threads/), for pages that are cross-origin
# isolated: the packed engine splits its products over two Web Workers that
# share the module's memory (wasm-bindgen-rayon). It needs wasm atomics, so a
# nightly toolchain with rust-src rebuilds std; without one the page plays on
# one thread (pkg/threads/ then holds a stub that says so). SMG_THREADS=0 skips it.
rm -rf pkg/threads && mkdir -p pkg/threads
# The page's types for either case: the default build's API plus the pool.
printf "export * from '../smg_wasm.js';\nexport { default } from '../smg_wasm.js';\nexport function initThreadPool(threads: number): Promise<void>;\n" > pkg/threads/index.d.ts
threads_stub() {
  echo "note: no threaded build ($1): the page will play on one thread"
  printf "export const unavailable = true;\nexport default async function init() { throw new Error('this site was built without the threaded module'); }\nexport async function initThreadPool() {}\nexport class Playground {}\n" > pkg/threads/smg_wasm.js
  cp pkg/threads/smg_wasm.js pkg/threads/index.js
  : > pkg/threads/smg_wasm_bg.wasm   # never fetched (build.json says so); the page's import needs a file
  echo '{ "available": false }' > pkg/threads/build.json
}
threads_build() {
  # Shared, imported memory (what the pool's workers instantiate with) and the TLS
  # exports wasm-bindgen's thread start-up needs.
  RUSTFLAGS='-C target-feature=+atomics,+bulk-memory,+mutable-globals,+simd128 -C link-arg=--shared-memory -C link-arg=--import-memory -C link-arg=--max-memory=1073741824 -C link-arg=--export=__wasm_init_tls -C link-arg=--export=__tls_size -C link-arg=--export=__tls_align -C link-arg=--export=__tls_base' \
    cargo +nightly build --locked --profile wasm-release --target wasm32-unknown-unknown \
    --target-dir target/wasm-threads -p smg-wasm -Z build-std=panic_abort,std &&
  wasm-bindgen --target web --remove-name-section --remove-producers-section --out-dir pkg/threads \
    --out-name smg_wasm target/wasm-threads/wasm32-unknown-unknown/wasm-release/smg_wasm.wasm &&
  # wasm-bindgen-rayon's worker imports the module by its folder.
  printf "export * from './smg_wasm.js';\nexport { default } from './smg_wasm.js';\n" > pkg/threads/index.js &&
  echo '{ "available": true }' > pkg/threads/build.json
}
if [ "${SMG_THREADS:-1}" = 0 ]; then
  threads_stub "SMG_THREADS=0"
elif ! cargo +nightly --version >/dev/null 2>&1 || [ ! -d "$(rustc +nightly --print sysroot)/lib/rustlib/src/rust/library" ]; then
  threads_stub "no nightly toolchain with rust-src: rustup component add rust-src --toolchain nightly"
elif ! threads_build; then
  # A nightly that cannot build it must not stop the page from being built.
  threads_stub "the nightly build failed; see above"
fi
(cd web && { [ -d node_modules ] || npm ci --no-audit --no-fund; } && npm run build)
mkdir -p web/dist/weights
cp weights/tgm.safetensors weights/mdm.safetensors weights/tgm.manifest.json weights/mdm.manifest.json web/dist/weights/
raw=$(stat -c %s pkg/smg_wasm_bg.wasm); gz=$(gzip -9 -c pkg/smg_wasm_bg.wasm | wc -c)
echo "wasm: $((raw / 1024)) KiB raw, $((gz / 1024)) KiB gzip; static site in web/dist/"
