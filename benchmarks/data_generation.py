"""Wall time and peak RSS of `python -m vip.data.generate` at the quick and full sizes.

Each size runs in a fresh child process (so its peak RSS is its own); budgets from the data
issue: quick ≤ 5 s, full ≤ 60 s and ≤ 2 GB. Timings on a shared machine are noisy.
    python benchmarks/data_generation.py [--sizes quick full] [--out /tmp/vip-bench]
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time

BUDGETS = {"quick": (5.0, None), "full": (60.0, 2.0)}


def measure(size: str, out_dir: str) -> tuple[float, float]:
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "vip.data.generate", f"size={size}", f"out_dir={out_dir}"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, usage = __import__("os").wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    if status != 0:
        raise SystemExit(f"generate size={size} failed (status {status})")
    return wall, usage.ru_maxrss / 1024**2  # Linux: kB → GB


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", nargs="+", default=["quick", "full"])
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    print(f"{'size':6} {'wall_s':>8} {'budget_s':>8} {'ratio':>6} {'rss_GB':>7} {'budget_GB':>9} {'ratio':>6}")
    for size in args.sizes:
        out = args.out or tempfile.mkdtemp(prefix=f"vip-data-{size}-")
        wall, rss = measure(size, out)
        tb, mb = BUDGETS[size]
        mr = f"{rss / mb:6.2f}" if mb else "     -"
        print(f"{size:6} {wall:8.1f} {tb:8.1f} {wall / tb:6.2f} {rss:7.3f} {str(mb or '-'):>9} {mr}")


if __name__ == "__main__":
    main()
