"""Hip-learning diagnosis: learning curves of short runs, per seed.

For each run folder: the training-time evaluation history (mean return and episode
length at each evaluation, deterministic policy, eval env) and, from the monitor logs,
per window of training steps the training episodes' median length, their longest,
and the fraction that outlived the zero-torque fall (> 120 control steps).

    python experiments/hip_diagnosis/summarize_runs.py runs/hip_diag/base_s* [--window 20000]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def monitor(run: Path):
    rows = []
    for f in sorted((run / "monitor").glob("env_*.monitor.csv")):
        d = np.atleast_1d(np.genfromtxt(f, delimiter=",", names=True, skip_header=1))
        if d.size:
            rows.append(np.stack([d["run_steps"], d["l"], d["r"]], 1))
    if not rows:
        return np.zeros((0, 3))
    m = np.concatenate(rows)
    m[:, 0] *= len(rows)  # per-env step counts -> run timesteps (approximately)
    return m[np.argsort(m[:, 0])]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--window", type=int, default=20000)
    args = ap.parse_args()
    for r in map(Path, args.runs):
        ev = r / "eval" / "evaluations.npz"
        print(f"== {r}")
        if ev.exists():
            d = np.load(ev)
            ts, res, ln = d["timesteps"], d["results"], d["ep_lengths"]
            print("  eval  " + " ".join(f"{int(t) // 1000}k:{res[i].mean():.0f}/{ln[i].mean():.0f}"
                                        for i, t in enumerate(ts)))
        m = monitor(r)
        if len(m):
            top = int(m[-1, 0])
            cells = []
            for lo in range(0, top, args.window):
                w = m[(m[:, 0] > lo) & (m[:, 0] <= lo + args.window)]
                if len(w):
                    cells.append(f"{lo // 1000}-{(lo + args.window) // 1000}k: med {np.median(w[:, 1]):.0f} "
                                 f"max {w[:, 1].max():.0f} >120 {np.mean(w[:, 1] > 120):.2f}")
            print("  train " + " | ".join(cells))


if __name__ == "__main__":
    sys.exit(main())
