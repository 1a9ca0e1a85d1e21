"""Inference runtimes for every architecture of the zoo, at the batch sizes the grid uses.

Why: the grid's simulation time is mostly the networks' forward calls, so a faster runtime would
be the cheapest speed-up — if it gives the same numbers. For each architecture (the project's own
classes with random weights: the shapes, not the weights, set the cost) and each batch size this
prints the median time per call of

  eager      torch fp32 under inference_mode (what the engine does)
  script     TorchScript, traced and frozen
  compile    torch.compile (inductor; compiled once per batch size, compile time not counted)
  onnx       ONNX Runtime, one thread: the session `inference.runtime=onnx` runs (vip.policies.onnx_runtime)
  unrolled   the same session of a recurrent net exported with its RNN/LSTM/GRU unrolled into one
             MatMul + activation per layer and time step, instead of ONNX's fused recurrent op
             (vip.models.unrolled; `onnx_unrolled` in the `inference.auto` table)
  bf16       torch eager under CPU autocast to bfloat16 (reduced precision)

as a ratio to eager, and the largest |output − eager output| over the batch. A runtime may be
adopted only where that deviation is ≤ 1e-6 (`ok`); reduced precision never is by default.
One torch thread, as in the grid's workers. Usage:
  python benchmarks/inference.py [--batches 1,30,330] [--repeats 30] [--skip compile,onnx]
"""
from __future__ import annotations

import argparse
import statistics
import time
import warnings

import numpy as np
import torch
from torch import nn

from vip.models.crash_gru import CrashGRU
from vip.models.mlp import MLPRegressor
from vip.models.recurrent import RecurrentRegressor
from vip.models.unrolled import unrolled

TOLERANCE = 1e-6  # largest |Δ output| per call for a runtime to be adoptable as the default


def sac_actor() -> nn.Module:
    """The SB3 SAC/DDPG actor's shape as the engine calls it: obs [cos θ, sin θ, ω] → tanh(μ)."""
    return nn.Sequential(nn.Linear(3, 256), nn.ReLU(), nn.Linear(256, 256), nn.ReLU(), nn.Linear(256, 1), nn.Tanh())


def architectures() -> dict[str, tuple[nn.Module, tuple[int, int]]]:
    """name → (module in eval mode, (window samples, features)); the zoo's configs' sizes."""
    torch.manual_seed(0)
    archs = {
        "MLP-0 (1 × 3)": MLPRegressor(window_s=0.0),
        "MLP-0.5 (26 × 3)": MLPRegressor(window_s=0.5),
        "RNN-0.2 (11 × 3)": RecurrentRegressor(cell="rnn", window_s=0.2),
        "LSTM-0.2 (11 × 3)": RecurrentRegressor(cell="lstm", window_s=0.2),
        "GRU-0.2 (11 × 3)": RecurrentRegressor(cell="gru", window_s=0.2),
        "LSTM-0.5 (26 × 3)": RecurrentRegressor(cell="lstm", window_s=0.5),
        "crash GRU (50 × 4)": CrashGRU(),
    }
    out = {name: (m.eval(), (m.n_steps if hasattr(m, "n_steps") else 50, 3 if hasattr(m, "n_steps") else 4))
           for name, m in archs.items()}
    out["SAC actor (3)"] = (sac_actor().eval(), (0, 3))
    return out


def example(shape: tuple[int, int], batch: int, rng: np.random.Generator) -> torch.Tensor:
    w, f = shape
    size = (batch, f) if w == 0 else (batch, w, f)
    return torch.as_tensor(rng.normal(size=size), dtype=torch.float32)


def timed(fn, x: torch.Tensor, repeats: int) -> tuple[float, np.ndarray]:
    """(median seconds per call, the output) after two warm-up calls."""
    with torch.inference_mode():
        for _ in range(2):
            y = fn(x)
        times = []
        for _ in range(repeats):
            t = time.perf_counter()
            y = fn(x)
            times.append(time.perf_counter() - t)
    return statistics.median(times), np.asarray(y, dtype=np.float64)


def runtimes(module: nn.Module, x: torch.Tensor, skip: set[str]) -> dict:
    """name → callable on a tensor (or the reason it is unavailable)."""
    out: dict = {"eager": module}
    if "script" not in skip:
        with torch.no_grad(), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out["script"] = torch.jit.freeze(torch.jit.trace(module, x).eval())
    if "compile" not in skip:
        out["compile"] = torch.compile(module, dynamic=False)
    if "onnx" not in skip:
        try:
            from vip.policies.onnx_runtime import session
        except ImportError as e:
            out["onnx"] = str(e)
        else:
            sess = session(module, (x.numpy(),))
            out["onnx"] = lambda t: sess.run(None, {"x0": t.numpy()})[0]
            flat = None if "unrolled" in skip else unrolled(module)
            if flat is not None:
                flat_sess = session(flat, (x.numpy(),))
                out["unrolled"] = lambda t: flat_sess.run(None, {"x0": t.numpy()})[0]
            elif "unrolled" not in skip:
                out["unrolled"] = "no recurrent layer"
    if "bf16" not in skip:
        def bf16(t, m=module):
            with torch.autocast("cpu", dtype=torch.bfloat16):
                return m(t).float()
        out["bf16"] = bf16
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--batches", default="1,30,330", help="batch sizes (rows per call), comma-separated")
    ap.add_argument("--repeats", type=int, default=30, help="timed calls per runtime and batch (median taken)")
    ap.add_argument("--skip", default="", help="runtimes to skip: script,compile,onnx,unrolled,bf16")
    args = ap.parse_args()
    torch.set_num_threads(1)
    batches = [int(b) for b in args.batches.split(",")]
    skip = {s for s in args.skip.split(",") if s}
    if "onnx" in skip:
        skip.add("unrolled")  # it runs the onnx session
    rng = np.random.default_rng(0)
    names = ["eager", "script", "compile", "onnx", "unrolled", "bf16"]
    shown = [n for n in names if n not in skip]
    print(f"torch {torch.__version__}, 1 thread; cells: time per call (eager) or ratio to eager, "
          f"and max |Δ| vs eager; ok = within {TOLERANCE:g}\n")
    print("| architecture | batch | " + " | ".join(shown) + " |")
    print("|---|---|" + "---|" * len(shown))
    verdict: dict[str, list[bool]] = {n: [] for n in shown if n != "eager"}
    gains: dict[str, list[float]] = {n: [] for n in verdict}
    failures: dict[str, str] = {}
    for arch, (module, shape) in architectures().items():
        for b in batches:
            x = example(shape, b, rng)
            fns = runtimes(module, x, skip)
            t0, y0 = timed(fns["eager"], x, args.repeats)
            cells = [f"{t0 * 1e3:.2f} ms"]
            for n in shown[1:]:
                fn = fns.get(n)
                if isinstance(fn, str):
                    cells.append("—")
                    continue
                try:
                    t, y = timed(fn, x, args.repeats)
                except RuntimeError as err:  # e.g. oneDNN has no bf16 kernel for this shape
                    failures.setdefault(n, str(err).splitlines()[0][:90])
                    cells.append("fails")
                    continue
                dev = float(np.max(np.abs(y.reshape(y0.shape) - y0)))
                ok = dev <= TOLERANCE
                verdict[n].append(ok)
                gains[n].append(t0 / t)
                cells.append(f"{t / t0:.2f}× · {dev:.1e}{' ok' if ok else ''}")
            print(f"| {arch} | {b} | " + " | ".join(cells) + " |", flush=True)
    print()
    for n in verdict:
        if not verdict[n]:
            print(f"{n}: unavailable — {fns.get(n)}")
            continue
        print(f"{n}: within {TOLERANCE:g} in {sum(verdict[n])}/{len(verdict[n])} cases; "
              f"speed-up over eager median {statistics.median(gains[n]):.2f}× "
              f"(range {min(gains[n]):.2f}–{max(gains[n]):.2f}×)"
              + (f"; fails where marked: {failures[n]}" if n in failures else ""))


if __name__ == "__main__":
    main()
