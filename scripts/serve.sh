#!/usr/bin/env bash
# Sets up and serves the playground on http://localhost:8080 with the committed weights.
# Needs: rustup (wasm32 target), wasm-bindgen-cli 0.2.130, node/npm. Installs what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
rustup target list --installed | grep -q wasm32-unknown-unknown || rustup target add wasm32-unknown-unknown
command -v wasm-bindgen >/dev/null && wasm-bindgen --version | grep -q 0.2.130 || cargo install wasm-bindgen-cli --version 0.2.130
./scripts/build-web.sh
echo "serving web/dist on http://localhost:${PORT:-8080} (Ctrl-C to stop)"
# Cross-origin isolated (COOP + COEP), so the page can run its threaded build.
cd web/dist && exec python3 - "${PORT:-8080}" <<'PY'
import http.server, sys
class Isolated(http.server.SimpleHTTPRequestHandler):
    extensions_map = {**http.server.SimpleHTTPRequestHandler.extensions_map, '.wasm': 'application/wasm', '.js': 'text/javascript'}
    def end_headers(self):
        self.send_header('Cross-Origin-Opener-Policy', 'same-origin')
        self.send_header('Cross-Origin-Embedder-Policy', 'require-corp')
        super().end_headers()
http.server.ThreadingHTTPServer(('127.0.0.1', int(sys.argv[1])), Isolated).serve_forever()
PY
