"""On-disk cache of exported ONNX graphs: a network exported once per machine, not once per process.

Why: every grid worker exports each network it runs (torch's exporter, 0.1–0.5 s per network:
3–4 s per cell group of the digital-twins grid, as long as loading the models), and the graph
depends only on things the key below covers, so a second process can read the bytes instead.

The key is a SHA-256 of everything the traced graph depends on: the source of every module of
the `vip` package (any edit invalidates every entry), the versions of torch, onnx and (when
loaded) stable-baselines3, the exporting options (`form`: fused or unrolled), the example's
shapes after the batch axis and dtypes, and for the program and each of its submodules the class,
the training flag, the plain attributes (ints, floats, strings, tuples: a twin's spread, a
regressor's head) and every parameter's and buffer's name, shape, dtype and bytes.
An entry is an ONNX protobuf (never a pickle), written to a temporary name and renamed, so a
reader sees a whole file or none; an entry ONNX Runtime cannot load is exported again.

Where: `$VIP_ONNX_CACHE` if set (`off` turns the cache off), else `$XDG_CACHE_HOME/vip/onnx`
(default `~/.cache/vip/onnx`).
"""
from __future__ import annotations

import hashlib
import os
import sys
import tempfile
from functools import cache
from pathlib import Path
from typing import Callable

import numpy as np

from vip.user_cache import user_cache_dir

CACHE_ENV = "VIP_ONNX_CACHE"
PLAIN = (bool, int, float, str, type(None))


def cache_dir() -> Path | None:
    """The cache's directory, or None when `$VIP_ONNX_CACHE` is `off`."""
    return user_cache_dir(CACHE_ENV, "onnx")


@cache
def _code_fingerprint() -> bytes:
    """The package's sources and the exporter's libraries' versions (once per process). onnx's
    version is read from its metadata: importing it costs ~1.5 s of CPU (its ml_dtypes), which a
    process that only reads cached graphs never needs."""
    from importlib.metadata import version

    import torch

    h = hashlib.sha256()
    root = Path(__file__).resolve().parents[1]  # the vip package
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    h.update(f"torch {torch.__version__} onnx {version('onnx')}".encode())
    return h.digest()


def _plain(value) -> bool:
    return isinstance(value, PLAIN) or (isinstance(value, tuple) and all(isinstance(v, PLAIN) for v in value))


def key(program: Callable, example: tuple[np.ndarray, ...], form: str) -> str:
    """The entry's name: a hex digest of what the exported graph depends on (module docstring)."""
    h = hashlib.sha256(_code_fingerprint())
    sb3 = sys.modules.get("stable_baselines3")
    h.update(f"form {form} sb3 {getattr(sb3, '__version__', None)}".encode())
    for a in example:
        h.update(f"example {a.shape[1:]} {a.dtype}".encode())
    for name, module in program.named_modules():
        attrs = sorted((k, repr(v)) for k, v in vars(module).items() if not k.startswith("_") and _plain(v))
        h.update(f"module {name} {type(module).__module__}.{type(module).__qualname__} {attrs}".encode())
    for name, tensor in program.state_dict().items():
        t = tensor.detach().cpu().contiguous()
        h.update(f"tensor {name} {tuple(t.shape)} {t.dtype}".encode())
        h.update(t.numpy().tobytes() if t.numel() else b"")
    return h.hexdigest()


def _entry(name: str) -> Path | None:
    root = cache_dir()
    return None if root is None else root / f"{name}.onnx"


def read(name: str) -> bytes | None:
    """The cached graph `name`, or None (no entry, or the cache off)."""
    path = _entry(name)
    try:
        return None if path is None else path.read_bytes()
    except OSError:
        return None


def write(name: str, graph: bytes) -> None:
    """Store `graph` as `name`, atomically; a cache that cannot be written is skipped silently
    (it only saves time)."""
    path = _entry(name)
    if path is None:
        return
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{name}.", suffix=".part")
    except OSError:
        return
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(graph)
        os.replace(tmp, path)
    except OSError:
        Path(tmp).unlink(missing_ok=True)


def forget(name: str) -> None:
    """Remove an entry ONNX Runtime could not load."""
    path = _entry(name)
    if path is not None:
        path.unlink(missing_ok=True)
