"""The export cache (vip.policies.onnx_cache): a second process reads the graph it would export,
bit for bit, and anything the graph depends on changes the entry."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from vip.models.crash_gru import CrashGRU
from vip.models.mlp import MLPRegressor
from vip.models.recurrent import build
from vip.models.dl_common import MixtureDraw
from vip.policies import onnx_cache, onnx_runtime


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv(onnx_cache.CACHE_ENV, str(tmp_path))
    return tmp_path


def no_export(monkeypatch):
    def refuse(*a, **k):
        raise AssertionError("exported although the graph was cached")
    monkeypatch.setattr(onnx_runtime, "export", refuse)


def twin(spread: float, seed: int = 0):
    torch.manual_seed(seed)
    m = build("rnn", window_s=0.2, sample_rate_hz=50.0, head="mixture", n_components=5).eval()
    return MixtureDraw(m, spread)


def example(program, batch=3):
    rng = np.random.default_rng(0)
    w = program.regressor.n_steps if hasattr(program, "regressor") else 50
    f = 3 if hasattr(program, "regressor") else 4
    x = rng.normal(size=(batch, w, f)).astype(np.float32)
    return (x, rng.uniform(size=batch).astype(np.float32), rng.normal(size=batch).astype(np.float32)) \
        if hasattr(program, "regressor") else (x,)


@pytest.mark.parametrize("unroll", [False, True])
def test_a_cached_graph_is_the_export_and_gives_the_same_bits(cache, monkeypatch, unroll):
    torch.manual_seed(0)
    program = twin(0.75)
    fresh = onnx_runtime.cached_session(program, example(program), unroll)  # a miss: exports and stores
    assert len(list(cache.glob("*.onnx"))) == 1 and not list(cache.glob("*.part"))
    no_export(monkeypatch)
    again = onnx_runtime.cached_session(twin(0.75), example(program), unroll)  # equal weights: a hit
    x = example(program, batch=40)
    a, b = fresh.run(None, dict(zip(["x0", "x1", "x2"], x)))[0], again.run(None, dict(zip(["x0", "x1", "x2"], x)))[0]
    assert np.array_equal(a, b)


def test_what_the_graph_depends_on_changes_the_entry():
    base = twin(0.75)
    ex = example(base)
    k = onnx_cache.key(base, ex, "onnx")
    assert onnx_cache.key(twin(0.75), ex, "onnx") == k  # the same weights and settings
    assert onnx_cache.key(twin(0.5), ex, "onnx") != k  # a twin's spread (a plain attribute)
    assert onnx_cache.key(twin(0.75, seed=1), ex, "onnx") != k  # other weights
    assert onnx_cache.key(base, ex, "onnx_unrolled") != k  # the other form
    other = twin(0.75)
    with torch.no_grad():
        other.regressor.t_std.mul_(2)  # a buffer (the target's normalisation)
    assert onnx_cache.key(other, ex, "onnx") != k
    torch.manual_seed(0)
    assert onnx_cache.key(MLPRegressor(window_s=0.2).eval(), ex[:1], "onnx") != k  # another class


def test_off_exports_every_time_and_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.setenv(onnx_cache.CACHE_ENV, "off")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    calls = []
    real = onnx_runtime.export
    monkeypatch.setattr(onnx_runtime, "export", lambda *a: calls.append(1) or real(*a))
    torch.manual_seed(0)
    m = CrashGRU().eval()
    for _ in range(2):
        onnx_runtime.cached_session(m, example(m), False)
    assert len(calls) == 2 and not any(tmp_path.rglob("*.onnx"))


def test_an_entry_onnx_runtime_cannot_load_is_exported_again(cache):
    torch.manual_seed(0)
    m = CrashGRU().eval()
    ex = example(m)
    name = onnx_cache.key(m, ex, "onnx")
    (cache / f"{name}.onnx").write_bytes(b"truncated")
    s = onnx_runtime.cached_session(m, ex, False)
    assert s.run(None, {"x0": ex[0]})[0].shape == (3,)
    assert (cache / f"{name}.onnx").read_bytes() != b"truncated"


def test_a_process_reading_cached_graphs_never_imports_the_exporter(cache):
    """The grid's workers do not import onnx or torch.onnx (~1.5 s of CPU each) when every graph
    is in the cache: a first process exports (and imports the exporter), a second only reads."""
    import subprocess
    import sys
    import textwrap

    code = textwrap.dedent("""
        import sys, numpy as np, torch
        from vip.models.crash_gru import CrashGRU
        from vip.policies import onnx_runtime
        torch.manual_seed(0)
        m = CrashGRU().eval()
        x = np.random.default_rng(0).normal(size=(3, 50, 4)).astype(np.float32)
        s = onnx_runtime.cached_session(m, (x,), False)
        assert s.run(None, {"x0": x})[0].shape == (3,)
        print(sorted(n for n in ("onnx", "torch.onnx") if n in sys.modules))
    """)
    env = {**__import__("os").environ, onnx_cache.CACHE_ENV: str(cache)}
    runs = [subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
            for _ in range(2)]
    assert runs[0].stdout.strip() == "['onnx', 'torch.onnx']"  # the miss exported
    assert runs[1].stdout.strip() == "[]", runs[1].stdout  # the hit only read the cache
    assert len(list(cache.glob("*.onnx"))) == 1
