"""Which runtime evaluates a policy's network: torch eager fp32 (the reference) or ONNX Runtime.

Why a choice: a grid's time is mostly the networks' forward calls, and ONNX Runtime (fp32, CPU,
one thread) stays within 1e-6 of torch eager per call on every architecture of the zoo
(benchmarks/inference.py) while being faster on some. `inference.runtime` (conf/inference/default.yaml)
picks it for the networks of a cell: `torch`, `onnx`, or `auto` — per architecture, what the
`inference.auto` table says (an architecture it does not list: torch), which may also name
`onnx_unrolled`: ONNX Runtime on the network with its recurrent layers written out as time steps
(vip.models.unrolled), the faster ONNX form of a plain RNN.

How it reaches the networks: a network policy (DLPolicy, GRUCrashPredictor, RLAssistant) is
built evaluating its network with torch, through a `Net` (float32 arrays in, a float32 array
out: the same shapes and dtype on every runtime). `vip.run` calls each built policy's
`use_runtime(settings)` once, before simulating, which swaps in an ONNX Runtime session where
the settings say so (vip.policies.onnx_runtime, imported only then). The pilot selection's solo
flights do the same with the cells' section (vip.solo_flights), so a twin is measured on the
runtime the grid flies it on; policies built anywhere else (the RL training's solo check,
fine-tuning, the interactive loop) stay on torch.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np

REFERENCE = "torch"  # eager fp32: what every other runtime is checked against
RUNTIMES = (REFERENCE, "onnx", "auto")
UNROLLED = "onnx_unrolled"
PER_NETWORK = (REFERENCE, "onnx", UNROLLED)  # what `auto` may pick for an architecture
# the names `inference.auto` keys the zoo's architectures by (DL regressors by their `arch`)
ARCHITECTURES = ("mlp", "rnn", "lstm", "gru", "crash_gru", "sac_actor", "td3_actor")


@dataclass(frozen=True)
class Inference:
    """A cell's `inference` section, validated (vip.config.inference_settings)."""

    runtime: str
    auto: Mapping[str, str]

    def runtime_for(self, arch: str | None) -> str:
        """One of PER_NETWORK for a network of architecture `arch` (None: one without an exported form)."""
        if arch is None:
            return REFERENCE
        if self.runtime == "auto":
            return self.auto.get(arch, REFERENCE)
        return self.runtime

    def needs_onnx(self) -> bool:
        return self.runtime == "onnx" or (self.runtime == "auto" and any(v != REFERENCE for v in self.auto.values()))


class TorchNet:
    """`program(*tensors)` on float32 arrays under torch.inference_mode: the reference path."""

    runtime = REFERENCE

    def __init__(self, program: Callable):
        import torch

        self._torch = torch
        self.program = program

    def __call__(self, *arrays: np.ndarray) -> np.ndarray:
        with self._torch.inference_mode():
            return self.program(*(self._torch.from_numpy(a) for a in arrays)).numpy()


def net(owner, program: Callable, example: tuple[np.ndarray, ...], arch: str | None,
        settings: Inference | None, variant: tuple = ("forward",)):
    """The Net evaluating `program` (`owner`'s forward, or a module around it) under `settings`'
    runtime for `arch` (None: torch). `example`: float32 inputs of the program's shapes at some
    batch size, for the export; `variant` tells apart the programs of one owner (its forward, a
    mixture draw at a spread) in the per-process session cache."""
    runtime = REFERENCE if settings is None else settings.runtime_for(arch)
    if runtime == REFERENCE:
        return TorchNet(program)
    # lazy: onnxruntime and the exporter load only for a cell that uses them
    from vip.policies.onnx_runtime import onnx_net

    return onnx_net(owner, variant, program, example, unroll=runtime == UNROLLED)
