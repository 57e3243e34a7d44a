"""ONNX Runtime (native, CPU) against the project's replan, side by side in
one run on this machine.

    python3 bench/ort_native.py [--reps 30] [--smg target/release/smg]

One replan = the TGM once + 8 MDM calls (batch 1, no guidance), the same
work `smg bench replan` times with guidance off. Prints a Markdown table
(median / p90 ms) with ORT at 1 and 2 intra-op threads, then runs
`smg bench replan` for the project's rows (packed engine and burn's flex
kernels, 2 threads and 1). Needs `pip install onnx onnxruntime numpy safetensors`.
"""
import argparse
import os
import subprocess
import time

import numpy as np
import onnxruntime as ort

import onnx_models as om


def replan_ms(tgm, mdm, rng, reps, steps=8):
    times = []
    for i in range(reps + 3):
        ti = om.tgm_inputs(rng)
        mi = om.mdm_inputs(rng)
        t0 = time.perf_counter()
        traj = tgm.run(None, ti)[0]
        mi["trajectory"] = traj
        x = mi["x_t"]
        for _ in range(steps):
            mi["x_t"] = x
            x0 = mdm.run(None, mi)[0]
            x = 0.6 * x0 + 0.4 * x + 0.1 * rng.standard_normal(x.shape).astype(np.float32)
        if i >= 3:
            times.append((time.perf_counter() - t0) * 1e3)
    times.sort()
    return times[len(times) // 2], times[min(len(times) - 1, len(times) * 9 // 10)]


def session(path, threads):
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    return ort.InferenceSession(path, opts, providers=["CPUExecutionProvider"])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=30)
    ap.add_argument("--smg", default=os.path.join(om.ROOT, "target", "release", "smg"))
    args = ap.parse_args()
    paths = om.export()
    rng = np.random.default_rng(1)
    print(f"| engine | ms per replan (median / p90) |\n|---|---|")
    for threads in (2, 1):
        med, p90 = replan_ms(session(paths["tgm"], threads), session(paths["mdm"], threads), rng, args.reps)
        print(f"| ONNX Runtime {ort.__version__} native, {threads} thread{'s' if threads > 1 else ''} | {med:.1f} / {p90:.1f} |", flush=True)
    if os.path.exists(args.smg):
        for threads in ("2", "1"):
            env = dict(os.environ, RAYON_NUM_THREADS=threads)
            print(f"\n`RAYON_NUM_THREADS={threads} smg bench replan --reps {args.reps}`:", flush=True)
            subprocess.run([args.smg, "bench", "replan", "--reps", str(args.reps)], env=env, check=True)
    else:
        print(f"(build the CLI for the project's rows: cargo build --release -p smg-cli; not found at {args.smg})")


if __name__ == "__main__":
    main()
