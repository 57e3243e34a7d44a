"""PyTorch against the project's CPU trainer, side by side in one run.

    python3 bench/torch_train.py [--reps 5] [--threads 2] [--smg target/release/smg]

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
"""
import argparse
import math
import os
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


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--smg", default="target/release/smg")
    ap.add_argument("--data", default="data/synth.safetensors")
    ap.add_argument("--no-bf16", action="store_true",
                    help="skip bf16 autocast (minutes per row on a CPU without bf16 hardware, where it runs at ~1 sample/s)")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    print(f"PyTorch {torch.__version__}, {a.threads} threads\n")
    print("| network | step | precision | batch | samples/s |")
    print("|---|---|---|---|---|")
    for bf16 in (False,) if a.no_bf16 else (False, True):
        for batch in (32, 64):
            for name, make in (("MDM", mdm), ("TGM", tgm)):
                rate = samples_per_s(make().train(), batch, bf16, a.reps)
                prec = "bf16 autocast" if bf16 else "fp32"
                print(f"| {name} | network + AdamW (PyTorch) | {prec} | {batch} | {rate:.1f} |", flush=True)
    if os.path.exists(a.smg):
        print()
        env = dict(os.environ, RAYON_NUM_THREADS=str(a.threads))
        subprocess.run([a.smg, "bench", "train", "--data", a.data, "--reps", str(a.reps)], env=env, check=False)


if __name__ == "__main__":
    main()
