#!/usr/bin/env bash
# The long CPU run: the v2 training data, then both networks warm-started from
# the weights in weights/ with the long schedules
# (configs/*_long.json; about 1.5 h each on 2 cores, run side by side with
# RAYON_NUM_THREADS=1). The manifests record the exact commands.
#   ./scripts/train.sh --out DIR   # write the weights to DIR instead of weights/ (the December 2 h run: --out weights/candidate)
#   ./scripts/train.sh --scratch  # from random initialisation instead of weights/
#   ./scripts/train.sh --full     # the paper's schedule (use a GPU build: --backend wgpu)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --locked -p smg-cli
[ -f data/synth.safetensors ] || ./target/release/smg data synth --frames 640000 --seed 11 --players 48 --out data/synth.safetensors
init_tgm=(--init weights/tgm.safetensors)
init_mdm=(--init weights/mdm.safetensors)
args=()
out=weights
while [ $# -gt 0 ]; do
  case "$1" in
    --scratch) init_tgm=(); init_mdm=() ;;
    --out) out="$2"; shift ;;
    *) args+=("$1") ;;
  esac
  shift
done
mkdir -p checkpoints
RAYON_NUM_THREADS=1 ./target/release/smg train tgm --config configs/tgm_long.json "${init_tgm[@]}" --data data/synth.safetensors --out "$out" "${args[@]}" > checkpoints/tgm.log 2>&1 &
tgm=$!
RAYON_NUM_THREADS=1 ./target/release/smg train mdm --config configs/mdm_long.json "${init_mdm[@]}" --data data/synth.safetensors --out "$out" "${args[@]}" > checkpoints/mdm.log 2>&1 &
mdm=$!
echo "training both networks; logs in checkpoints/tgm.log and checkpoints/mdm.log"
wait $tgm
wait $mdm
