"""A network's forward as an ONNX Runtime session: exported (or read from the export cache) when
its policy is built for a cell, run on the CPU in fp32 with one intra-op and one inter-op thread,
sequentially.

Why these settings: they are the ones benchmarks/inference.py measured within 1e-6 of torch
eager per call; one thread because each grid worker owns one core (vip.run sets torch to one
thread for the same reason). The export is torch's TorchScript-based exporter (`dynamo=False`,
which needs the `onnx` package but not onnxscript) with the batch axis dynamic, so one session
serves every batch the engine hands a policy (a cell's trials, a whole group's rows).

`unroll=True` exports the program with its recurrent layers written out as time steps
(vip.models.unrolled) instead of ONNX's fused recurrent ops: the `onnx_unrolled` runtime.

The exported bytes are kept in the machine's export cache (vip.policies.onnx_cache), so later
processes skip the export. One session per (loaded model, variant, form) per process: the
registry builds each version once per process (vip.registry.load), and a sweep builds the same
pilot for many cell groups. A session
holds the weights as they were at export, so a module trained in place afterwards would keep
its old session; vip.run exports only the registry's loaded models, which nothing trains.
"""
from __future__ import annotations

import io
import warnings
import weakref
from typing import Callable

import numpy as np

from vip.policies import onnx_cache
from vip.policies.inference import UNROLLED

try:
    import onnxruntime as ort
except ImportError:  # a core dependency; missing only in a broken environment
    raise ImportError("inference.runtime=onnx needs onnxruntime and onnx: install vip's dependencies "
                      "(pip install -e .)") from None

_SESSIONS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()  # owner module → {variant: session}


class OnnxNet:
    """A session as a Net (vip.policies.inference): float32 arrays in, the first output out;
    `runtime` names the form (onnx, onnx_unrolled)."""

    def __init__(self, session: "ort.InferenceSession", runtime: str = "onnx"):
        self.session = session
        self.runtime = runtime
        self.inputs = [i.name for i in session.get_inputs()]

    def __call__(self, *arrays: np.ndarray) -> np.ndarray:
        feed = {name: np.ascontiguousarray(a, dtype=np.float32) for name, a in zip(self.inputs, arrays)}
        return self.session.run(None, feed)[0]


def export(program: Callable, example: tuple[np.ndarray, ...]) -> bytes:
    """`program` (a torch module, put in eval mode) traced on `example` → ONNX bytes, batch axis dynamic."""
    import torch

    names = [f"x{i}" for i in range(len(example))]
    # in eval mode first: the exporter sets it for the trace and then restores the mode it found,
    # recursively, so a wrapper still in training mode would switch the model it wraps, which the
    # torch path shares, to training mode (dropout on)
    program.eval()
    buf = io.BytesIO()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # tracer warnings on the modules' Python-side shape checks
        torch.onnx.export(program, tuple(torch.from_numpy(np.ascontiguousarray(a, dtype=np.float32)) for a in example),
                          buf, input_names=names, output_names=["y"], dynamo=False,
                          dynamic_axes={n: {0: "batch"} for n in (*names, "y")})
    return buf.getvalue()


def session(program: Callable, example: tuple[np.ndarray, ...]) -> "ort.InferenceSession":
    """A fresh CPU session of `program` with the settings above (uncached: the benchmark's)."""
    return _session(export(program, example))


def _session(graph: bytes) -> "ort.InferenceSession":
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = opts.inter_op_num_threads = 1
    opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    opts.log_severity_level = 3  # errors only: the exporter's graphs draw harmless optimizer notes
    return ort.InferenceSession(graph, opts, providers=["CPUExecutionProvider"])


def cached_session(program: Callable, example: tuple[np.ndarray, ...], unroll: bool) -> "ort.InferenceSession":
    """A session of `program` (unrolled or not) from the machine's export cache
    (vip.policies.onnx_cache), exporting and storing the graph on a miss."""
    program.eval()  # the mode the export traces in, and so the one the key records
    name = onnx_cache.key(program, example, UNROLLED if unroll else "onnx")
    graph = onnx_cache.read(name)
    if graph is not None:
        try:
            return _session(graph)
        except Exception:  # noqa: BLE001 — an entry ONNX Runtime cannot load (truncated by a full disk, …)
            onnx_cache.forget(name)
    if unroll:
        # lazy: vip.models imports torch, which this module leaves to the exporter's call
        from vip.models.unrolled import unrolled

        program = unrolled(program) or program  # a network without recurrent layers: as it is
    graph = export(program, example)
    onnx_cache.write(name, graph)
    return _session(graph)


def onnx_net(owner, variant: tuple, program: Callable, example: tuple[np.ndarray, ...],
             unroll: bool = False) -> OnnxNet:
    """The Net of `owner`'s `variant` (unrolled or not), exporting `program` the first time this
    process asks."""
    per_model = _SESSIONS.setdefault(owner, {})
    key = (*variant, "unrolled") if unroll else variant
    if key not in per_model:
        per_model[key] = cached_session(program, example, unroll)
    return OnnxNet(per_model[key], UNROLLED if unroll else "onnx")
