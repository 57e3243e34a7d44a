"""PyTorch against the project's CPU trainer, side by side in one run.

    python3 bench/torch_train.py [--reps 5] [--threads 2] [--smg target/release/smg]
    python3 bench/torch_train.py --no-bf16 --rounds 4   # alternate, best of each


Times one training step of each paper-sized network — forward, backward of
a mean-squared loss on the output, AdamW (per-tensor clipping is not in
torch's optimizer, so none here) — in fp32 and in bf16 autocast, at batch
32 and 64, on `--threads` intra-op threads, and prints samples per second
as a Markdown table; then runs `smg bench train` (the same shapes on the
CPU trainer, network + AdamW and the MDM's full step with its losses).

The networks are the project's token networks: a post-norm
`TransformerEncoder` (GELU, dropout 0.1, d = 256, 4 heads, d_ff = 1024)
over 102 tokens × 4 layers (MDM: timestep MLP, skill, 45 trajectory, 10
past, 45 noisy frames; head 256 → 168 on the last 45) and 57 tokens × 8
layers (TGM: skill, 10 past, goal, 45 noise; head 256 → 8). Needs
`pip install torch`.

`--rounds N` runs PyTorch's fp32 rows and the CPU trainer's f32 rows one after
the other N times and ends with the best of each over the rounds and their
ratio, best against best: on a shared machine whose speed drifts by tens of
percent within minutes, one round each can compare a quiet minute with a busy one.
"""
import argparse
import math
import os
import re
import subprocess
import time

import torch
from torch import nn


class TokenNet(nn.Module):
    """Groups of input rows embedded to tokens, positions, encoder, head."""

    def __init__(self, groups, layers, d_out, d=256, heads=4, d_ff=1024):
        super().__init__()
        self.groups = groups
        self.embed = nn.ModuleList(
            nn.Sequential(nn.Linear(d_in, d), nn.SiLU(), nn.Linear(d, d)) if mlp else nn.Linear(d_in, d)
            for (_, d_in, mlp) in groups
        )
        tokens = sum(t for (t, _, _) in groups)
        pos = torch.zeros(tokens, d)
        i = torch.arange(tokens).unsqueeze(1)
        w = torch.exp(-math.log(10000.0) * torch.arange(0, d, 2) / d)
        pos[:, 0::2] = torch.sin(i * w)
        pos[:, 1::2] = torch.cos(i * w)
        self.register_buffer("pos", pos)
        layer = nn.TransformerEncoderLayer(d, heads, d_ff, 0.1, activation="gelu", batch_first=True)
        self.encoder = nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)
        self.out_tokens = groups[-1][0]
        self.head = nn.Linear(d, d_out)

    def forward(self, inputs):
        x = torch.cat([e(v) for e, v in zip(self.embed, inputs)], 1) + self.pos
        h = self.encoder(x)
        return self.head(h[:, -self.out_tokens:])


def mdm():
    return TokenNet([(1, 256, True), (1, 6, False), (45, 8, False), (10, 168, False), (45, 168, False)], 4, 168)


def tgm():
    return TokenNet([(1, 6, False), (10, 8, False), (1, 8, False), (45, 8, False)], 8, 8)


def samples_per_s(net, batch, bf16, reps):
    opt = torch.optim.AdamW(net.parameters(), lr=1e-4, weight_decay=0.0)
    inputs = [torch.randn(batch, t, d_in) for (t, d_in, _) in net.groups]
    target = torch.randn(batch, net.out_tokens, net.head.out_features)

    def step():
        opt.zero_grad(set_to_none=True)
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            out = net(inputs)
        loss = ((out.float() - target) ** 2).mean()
        loss.backward()
        opt.step()

    step()
    best = float("inf")
    for _ in range(reps):
        t0 = time.perf_counter()
        step()
        best = min(best, time.perf_counter() - t0)
    return batch / best


def torch_rows(bf16_too, reps):
    """PyTorch's rows: {(network, precision, batch): samples/s}, printed as they come."""
    rows = {}
    for bf16 in (False, True) if bf16_too else (False,):
        for batch in (32, 64):
            for name, make in (("MDM", mdm), ("TGM", tgm)):
                rate = samples_per_s(make().train(), batch, bf16, reps)
                prec = "bf16 autocast" if bf16 else "fp32"
                rows[(name, prec, batch)] = rate
                print(f"| {name} | network + AdamW (PyTorch) | {prec} | {batch} | {rate:.1f} |", flush=True)
    return rows


def smg_rows(a, precision=None):
    """The CPU trainer's rows of `smg bench train`: {(network, step, precision, batch): samples/s}."""
    env = dict(os.environ, RAYON_NUM_THREADS=str(a.threads))
    cmd = [a.smg, "bench", "train", "--data", a.data, "--reps", str(a.reps)]
    if precision:
        cmd += ["--precision", precision]
    out = subprocess.run(cmd, env=env, check=False, capture_output=True, text=True).stdout
    print(out, end="", flush=True)
    rows = {}
    for line in out.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) >= 5 and cells[0] in ("MDM", "TGM") and re.fullmatch(r"[0-9.]+", cells[4]):
            rows[(cells[0], cells[1], cells[2], int(cells[3]))] = float(cells[4])
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--smg", default="target/release/smg")
    ap.add_argument("--data", default="data/synth.safetensors")
    ap.add_argument("--no-bf16", action="store_true",
                    help="skip bf16 autocast (minutes per row on a CPU without bf16 hardware, where it runs at ~1 sample/s)")
    ap.add_argument("--rounds", type=int, default=1,
                    help="alternate PyTorch and the CPU trainer this many times; end with the best of each")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    print(f"PyTorch {torch.__version__}, {a.threads} threads\n")
    best_torch, best_smg = {}, {}
    for round_ in range(a.rounds):
        if a.rounds > 1:
            print(f"\nround {round_ + 1} of {a.rounds}\n")
        print("| network | step | precision | batch | samples/s |")
        print("|---|---|---|---|---|")
        for key, rate in torch_rows(not a.no_bf16, a.reps).items():
            best_torch[key] = max(rate, best_torch.get(key, 0.0))
        if os.path.exists(a.smg):
            print()
            for key, rate in smg_rows(a, "f32" if a.no_bf16 else None).items():
                best_smg[key] = max(rate, best_smg.get(key, 0.0))
    if best_smg:
        title = f"best of {a.rounds} rounds" if a.rounds > 1 else "this run"
        print(f"\n{title}, samples/s: each side's best configuration (precision, batch), best ÷ best\n")
        print("| network | PyTorch's best | CPU trainer's best (network + AdamW) | × | CPU trainer full step, best |")
        print("|---|---|---|---|---|")
        for name in ("MDM", "TGM"):
            t = max(((v, f"{p}, batch {b}") for (n, p, b), v in best_torch.items() if n == name), default=(0.0, "–"))
            c = max(((v, f"{p}, batch {b}") for (n, step, p, b), v in best_smg.items()
                     if n == name and step.startswith("network")), default=(0.0, "–"))
            f = max(((v, f"{p}, batch {b}") for (n, step, p, b), v in best_smg.items()
                     if n == name and step.startswith("full")), default=(0.0, "–"))
            ratio = c[0] / t[0] if t[0] > 0 else float("nan")
            full = f"{f[0]:.1f} ({f[1]})" if f[0] > 0 else "–"
            print(f"| {name} | {t[0]:.1f} ({t[1]}) | {c[0]:.1f} ({c[1]}) | {ratio:.2f} × | {full} |")

if __name__ == "__main__":
    main()
