"""Crash-gate benchmark: wall time of one 3 × 30-s cell with the crash predictor gated vs always.

Why: evaluating the GRU only where it can change the decision (12° < |θ| ≤ 15°) is the engine's
default; this measures what that saves against `evaluate: always` (full probability traces).

The cell is composed from the run config groups, so any registered pilot / assistant works:
    python benchmarks/crash_gate.py                                  # pd pilot, pd assistant, gru
    python benchmarks/crash_gate.py pilot=<twin> assistant=<sb3 assistant> tracking.uri=...
    python benchmarks/crash_gate.py --untrained                      # random-weight GRU (timing only)
The predictor is `crash_predictor=gru` (the registered `vip-crash-gru`); `--untrained` swaps in a
seeded random-weight network of the same shape when none is registered. Model loading is not
timed; one torch thread. Prints min and median wall seconds and the minimum process CPU seconds
(less sensitive to other jobs on shared cores) over --repeats runs per mode — `none` (no
predictor, angle-only gate) as the engine's baseline — and how many predictor rows each mode
evaluated.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parent.parent


def build(overrides: list[str], untrained: bool):
    from hydra import compose, initialize_config_dir

    from vip import tracking
    from vip.config import validate
    from vip.cells import build_cell
    from vip.sim.engine import CrashGate

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=["assistant=pd", "crash_predictor=gru", *overrides])
    rc = validate(cfg)
    tracking.prepare_store(rc.tracking)  # registered models resolve against the configured store
    rc = replace(rc, crash_predictor=replace(rc.crash_predictor, target=None)) if untrained else rc
    pilot, assistant, gate = build_cell(rc)
    if untrained:
        from vip.models.crash_gru import CrashGRU
        from vip.policies.crash import GRUCrashPredictor

        torch.manual_seed(0)
        gate = CrashGate(GRUCrashPredictor(CrashGRU().eval()), gate=rc.crash_predictor.gate)
    trial = replace(rc.trial, n_trials=3, duration_s=30.0)
    return rc, trial, pilot, assistant, gate


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--untrained", action="store_true", help="random-weight GRU instead of the registered one")
    args, overrides = ap.parse_known_args(argv)
    torch.set_num_threads(1)
    from vip.sim.engine import CrashGate, simulate

    rc, trial, pilot, assistant, gate = build(overrides, args.untrained)
    print(f"cell: pilot={pilot.name} assistant={getattr(assistant, 'name', None)} predictor={gate.predictor.name} "
          f"physics={rc.physics.name} trials={trial.n_trials} × {trial.duration_s:g} s")
    for mode in ("none", "gated", "always"):
        g = None if mode == "none" else CrashGate(gate.predictor, gate=gate.gate, evaluate=mode)
        times, cpu, evaluated, crashes = [], [], 0, 0
        for _ in range(args.repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            log = simulate(rc.physics, trial, pilot, assistant, g)
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
            evaluated = int(np.isfinite(log.crash_prob[:, ::4]).sum())
            crashes = int(log.crash.sum())
        print(f"{mode:6s}: wall min {min(times):.2f} s, median {statistics.median(times):.2f} s; "
              f"CPU min {min(cpu):.2f} s ({evaluated} predictor rows evaluated, {crashes} crashes)")


if __name__ == "__main__":
    os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
    sys.path.insert(0, str(ROOT))
    main()
