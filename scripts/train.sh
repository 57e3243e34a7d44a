#!/usr/bin/env bash
# The shipped default training of both networks on the CPU (reduced schedule; see configs/*.json).
# Pass --full to use the paper's schedule (a GPU build is needed for that to be practical).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --locked -p smg-cli
[ -f data/synth.safetensors ] || ./target/release/smg data synth --frames 320000 --seed 1 --out data/synth.safetensors
./target/release/smg train tgm --data data/synth.safetensors --out weights "$@"
./target/release/smg train mdm --data data/synth.safetensors --out weights "$@"
