"""Wall time of the human-subject study without people (`vip.hitl_sim`) at its own sizes:
4 synthetic participants × 2 sessions × 9 trials × 30 s, fine-tuning and the report, in a
throw-away MLflow store. Prints the total against the 5-minute budget and the stage timings the
run records itself. Tests check the files and step counts only.
    python benchmarks/hitl_sim.py [--out /tmp/vip-hitl] [override ...]
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")

BUDGET_S = 300.0


def main() -> None:
    from vip.hitl_sim import compose
    from vip.simulated_study import simulate_study

    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=None)
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()
    root = args.out or tempfile.mkdtemp(prefix="vip-hitl-")
    overrides = [f"study.out_dir={root}/sim", f"tracking.uri=sqlite:///{root}/mlflow.db",
                 f"tracking.artifact_root={root}/artifacts", *args.overrides]
    t0 = time.perf_counter()
    res = simulate_study(compose("hitl_sim", overrides), say=lambda m: None)
    wall = time.perf_counter() - t0
    print(f"hitl-sim, {len(res['participants'])} participants x 2 sessions + fine-tuning + report: "
          f"{wall:.1f} s (budget {BUDGET_S:.0f} s, ratio {wall / BUDGET_S:.2f})")
    for stage, seconds in res["timings"].items():
        print(f"  {stage:12} {seconds:7.1f} s")


if __name__ == "__main__":
    main()
