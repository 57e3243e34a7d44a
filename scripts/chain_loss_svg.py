#!/usr/bin/env python3
"""Draws the loss curve of a chain of training runs (each warm-started from the
last one's EMA) as one SVG: the runs' `log.jsonl` files one after another on a
shared axis of windows seen, a line where each run starts.

    scripts/chain_loss_svg.py --title "MDM, runs 24-27" --out weights/mdm_loss.svg \
        run24=~/smg-train/run24/ck/mdm/log.jsonl:32 run25=...:32 ...

Each argument is NAME=PATH:BATCH[:LAST] (BATCH: windows per step; LAST: the step
the run was taken at, where its log goes on past the checkpoint that was used). Only the standard
library is used, so it runs wherever the repository does.
"""

import argparse
import json
import math
import sys

W, H = 760, 360
LEFT, RIGHT, TOP, BOTTOM = 64, 16, 36, 48


def read_run(spec):
    name, rest = spec.split("=", 1)
    fields = rest.split(":")
    if len(fields) not in (2, 3):
        sys.exit(f"{spec}: expected NAME=PATH:BATCH[:LAST]")
    path, batch = fields[0], fields[1]
    last = int(fields[2]) if len(fields) == 3 else None
    points = []
    with open(path) as f:
        for line_no, line in enumerate(f, 1):
            line = line.strip()
            if not line:
                continue
            try:
                p = json.loads(line)
            except json.JSONDecodeError as e:
                sys.exit(f"{path}:{line_no}: not JSON ({e})")
            points.append(p)
    # A resumed run logs again from its checkpoint: keep the last entry per step.
    by_step = {p["step"]: p for p in points if last is None or p["step"] <= last}
    return name, [by_step[s] for s in sorted(by_step)], int(batch)


def finite(v):
    return v is not None and isinstance(v, (int, float)) and math.isfinite(v)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--title", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--smooth", type=int, default=10, help="training-loss points per moving average")
    ap.add_argument("runs", nargs="+", help="NAME=PATH:BATCH[:LAST]")
    a = ap.parse_args()

    train, held, starts = [], [], []
    offset = 0
    for spec in a.runs:
        name, points, batch = read_run(spec)
        starts.append((offset, name))
        for p in points:
            x = offset + p["step"] * batch
            if finite(p.get("train")):
                train.append((x, p["train"]))
            if finite(p.get("held_out")):
                held.append((x, p["held_out"]))
        offset += (points[-1]["step"] if points else 0) * batch
    if not train:
        sys.exit("no training-loss points")

    k = max(1, a.smooth)
    smooth = []
    for i in range(len(train)):
        window = train[max(0, i - k + 1) : i + 1]
        smooth.append((train[i][0], sum(v for _, v in window) / len(window)))

    ys = [v for _, v in smooth] + [v for _, v in held]
    lo, hi = min(ys), max(ys)
    pad = (hi - lo) * 0.08 or 0.1
    lo, hi = lo - pad, hi + pad
    x_max = max(offset, 1)

    def sx(x):
        return LEFT + (W - LEFT - RIGHT) * x / x_max

    def sy(y):
        return TOP + (H - TOP - BOTTOM) * (1 - (y - lo) / (hi - lo))

    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="sans-serif" font-size="12">',
        f'<rect width="{W}" height="{H}" fill="white"/>',
        f'<text x="{W / 2}" y="20" text-anchor="middle" font-size="14">{a.title}</text>',
    ]
    for i in range(6):
        y = lo + (hi - lo) * i / 5
        out.append(f'<line x1="{LEFT}" x2="{W - RIGHT}" y1="{sy(y):.1f}" y2="{sy(y):.1f}" stroke="#eee"/>')
        out.append(f'<text x="{LEFT - 6}" y="{sy(y) + 4:.1f}" text-anchor="end">{y:.2f}</text>')
    for i in range(6):
        x = x_max * i / 5
        out.append(f'<text x="{sx(x):.1f}" y="{H - BOTTOM + 16}" text-anchor="middle">{x / 1000:.0f} k</text>')
    out.append(f'<text x="{W / 2}" y="{H - 10}" text-anchor="middle">windows seen in this chain</text>')
    for x, name in starts:
        out.append(f'<line x1="{sx(x):.1f}" x2="{sx(x):.1f}" y1="{TOP}" y2="{H - BOTTOM}" stroke="#bbb" stroke-dasharray="4 3"/>')
        out.append(f'<text x="{sx(x) + 4:.1f}" y="{TOP + 12}" fill="#777">{name}</text>')
    path = " ".join(f"{'M' if i == 0 else 'L'}{sx(x):.1f},{sy(y):.1f}" for i, (x, y) in enumerate(smooth))
    out.append(f'<path d="{path}" fill="none" stroke="#1f77b4" stroke-width="1.5"/>')
    for x, y in held:
        out.append(f'<circle cx="{sx(x):.1f}" cy="{sy(y):.1f}" r="3" fill="#d62728"/>')
    out.append(f'<line x1="{W - 190}" x2="{W - 170}" y1="{TOP + 30}" y2="{TOP + 30}" stroke="#1f77b4" stroke-width="1.5"/>')
    out.append(f'<text x="{W - 165}" y="{TOP + 34}">training loss (moving average)</text>')
    out.append(f'<circle cx="{W - 180}" cy="{TOP + 48}" r="3" fill="#d62728"/>')
    out.append(f'<text x="{W - 165}" y="{TOP + 52}">held-out loss</text>')
    out.append("</svg>")
    with open(a.out, "w") as f:
        f.write("\n".join(out) + "\n")
    print(f"wrote {a.out}: {len(train)} training and {len(held)} held-out points, {offset} windows")


if __name__ == "__main__":
    main()
