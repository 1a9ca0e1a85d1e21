"""Per-cell analysis costs: `vip.metrics.per_trial` on a 30 × 6000-step cell (the largest the
grid logs) and `vip.plots.phase_plot` of 18 000 points (a 3 × 30-s cell at 200 Hz).

Prints the best of `--repeats` runs after one warm-up (the first plot pays for font caches).
The figures the project aims at: per_trial under 50 ms, the phase plot under 0.5 s; tests check
what these functions compute, never how fast, so a loaded machine shows up here only.
    python benchmarks/analysis.py [--repeats 3]
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from vip.metrics import per_trial
from vip.plots import phase_plot


def random_cell(trials: int, steps: int, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    n = trials * steps
    return pd.DataFrame({
        "trial": np.repeat(np.arange(trials), steps), "step": np.tile(np.arange(steps), trials),
        "theta_deg": rng.normal(0, 20, n), "omega_deg_s": rng.normal(0, 60, n),
        "d": rng.uniform(-1, 1, n), "actor": rng.choice(np.array([1, 3], np.int8), n),
        "triggered": rng.uniform(size=n) < 0.3, "reset": np.zeros(n, bool),
        "crash": rng.uniform(size=n) < 0.001,
    })


def best_of(repeats: int, fn, *args) -> float:
    fn(*args)  # warm-up
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn(*args)
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    cell = random_cell(30, 6000)
    print(f"per_trial, 30 x 6000 steps: {best_of(args.repeats, per_trial, cell) * 1e3:7.1f} ms  (aim < 50 ms)")
    points = random_cell(1, 18000, seed=1)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "phase.png"
        print(f"phase_plot, 18000 points:   {best_of(args.repeats, phase_plot, points, path) * 1e3:7.1f} ms  "
              "(aim < 500 ms)")


if __name__ == "__main__":
    main()
