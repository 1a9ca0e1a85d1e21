"""Torch's intra-op threads, set the same way by every process that runs a network.

Jobs and worker processes share the machine's cores (two per job on two cores measured ~4× slower
than one), so each process that trains or flies a network uses one thread."""
from __future__ import annotations


def one_torch_thread() -> None:
    """One intra-op thread for this process (imports torch: call it where torch is needed anyway)."""
    import torch

    torch.set_num_threads(1)
