#!/usr/bin/env bash
# Sets up and serves the project on http://localhost:8080.
# Provisional until the playground lands: builds the CLI, generates the
# synthetic dataset and its preview images, and serves docs/ (index.html
# shows every skill's preview).
set -euo pipefail
cd "$(dirname "$0")/.."
PORT="${PORT:-8080}"
cargo build --release --locked -p smg-cli
./target/release/smg data synth --frames 320000 --seed 1 --out data/synth.safetensors
./target/release/smg data stats data/synth.safetensors > docs/data/stats.md
for k in _dribble_ _move_ _stand_ _shoot_ _celebrate_ step_over drag_back cruyff elastico roulette; do
  ./target/release/smg data preview data/synth.safetensors --clip "$k" --out "docs/data/previews/$(echo "$k" | tr -d _).png"
done
echo "serving docs/ on http://localhost:$PORT"
exec python3 -m http.server "$PORT" --directory docs
