"""The one Policy protocol every pilot, assistant and crash predictor follows (owned by the engine, so it lives in sim/).

The engine keeps a per-trial history of physics steps (200 Hz) with the columns of `HISTORY_COLUMNS`
and hands each policy, at the policy's own `sample_rate_hz`, a window of the last
`window_samples` samples taken at that rate (oldest first, newest = the current state).
Its output is held between updates (a 50-Hz policy acts on every 4th 5-ms step).

Window array: shape (B, window_samples, 4), float64, columns
    THETA   θ in rad
    OMEGA   ω in rad/s
    D       the deflection executed on the step that led to that sample (VIP sign, in [−1, 1]):
            the most recent deflection known when the state was sensed, as in REF and in the
            MARS rows (joystick beside state); the current step's deflection is not chosen yet
    DESTAB  1.0 if that executed deflection was destabilizing, else 0.0
After a reset (trial start or crash), the window is filled with the reset state (d = 0): a model
never sees the state from before the crash.

`act` returns shape (B,): a deflection for pilots and assistants (clipped to [−1, 1] by the engine),
a crash probability in [0, 1] for crash predictors. `rows` says which trials of the cell the batch
holds (the engine may pass a subset, e.g. only trials where the crash predictor can change the
decision); stateful policies index their state with it.
"""
from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

import numpy as np

THETA, OMEGA, D, DESTAB = 0, 1, 2, 3
HISTORY_COLUMNS = ("theta_rad", "omega_rad_s", "d", "destab")


def window_samples(window_s: float, sample_rate_hz: float, include_current: bool = True) -> int:
    """Samples in a window of window_s seconds at sample_rate_hz.

    With include_current (DL models): int(window_s·rate) + 1 (0 s → 1, 0.2 s at 50 Hz → 11).
    Without (the crash predictor): int(window_s·rate) (1.0 s at 50 Hz → 50).
    """
    n = int(math.floor(window_s * sample_rate_hz + 1e-9))
    return n + 1 if include_current else max(n, 1)


@runtime_checkable
class Policy(Protocol):
    name: str
    sample_rate_hz: float
    window_s: float
    future_s: float
    window_samples: int

    def reset(self, n_trials: int, rngs: list[np.random.Generator]) -> None:
        """Start a batch of n_trials trials; rngs[i] is trial i's own generator for this policy."""

    def on_crash(self, rows: np.ndarray) -> None:
        """Trials `rows` just crashed and were reset: drop any state that refers to before."""

    def act(self, window: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """Return one output per row of the batch, shape (len(rows),)."""


class StatelessPolicy:
    """Base for policies without per-trial state (networks, analytic controllers)."""

    name = "policy"
    pure = False  # True: the output depends on the window only (no generator): the engine may skip rows
    sample_rate_hz = 50.0
    window_s = 0.0
    future_s = 0.0

    @property
    def window_samples(self) -> int:
        return window_samples(self.window_s, self.sample_rate_hz)

    def reset(self, n_trials: int, rngs: list[np.random.Generator]) -> None:
        self.n_trials = n_trials
        self.rngs = rngs

    def on_crash(self, rows: np.ndarray) -> None:
        pass

    def act(self, window: np.ndarray, rows: np.ndarray) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError


def unique_rows(x: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """(indices of the distinct rows of x, inverse map) when some rows repeat, else None.

    Cells of one pilot fly identical trials until a suggestion changes one of them (common random
    numbers), so a network called for all of them often sees the same window many times; it
    then runs once per distinct window. The result of a row equals its own evaluation up to the
    last float32 bit that a batch size can change.

    The answer is `np.unique(x, axis=0, return_index=True, return_inverse=True)`'s exactly (the
    distinct rows in lexicographic order of their values, each represented by its first
    occurrence), so the batch a network sees is the same, row for row; it is found by sorting
    each row's bytes as one key (-0.0 made +0.0 first, so rows equal as numbers have equal
    bytes), 3–9× faster on the engine's batches, where `np.unique(axis=0)` cost a third of a
    small network's call. Rows holding NaN take `np.unique` itself."""
    flat = np.ascontiguousarray(x.reshape(x.shape[0], -1))
    n = flat.shape[0]
    if n < 2:
        return None
    if flat.dtype.kind != "f":
        return _unique_rows_numpy(flat)
    z = flat + flat.dtype.type(0)  # -0.0 + 0.0 = +0.0
    if np.isnan(z).any():
        return _unique_rows_numpy(flat)
    if _all_distinct(z):
        return None
    keys = z.view(np.dtype((np.void, z.dtype.itemsize * z.shape[1]))).ravel()
    _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    if first.size == n:
        return None
    order = np.lexsort(z[first].T[::-1])  # byte order → np.unique's order (by value, column by column)
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    return first[order], rank[inverse.reshape(-1)]


# odd 64-bit multipliers, one per column, of the rows' hash in `_all_distinct` (fixed: a hash
# decides only whether the exact search runs, never its answer)
_HASH_WEIGHTS = np.random.default_rng(0).integers(1, 2**63, size=1024, dtype=np.uint64) | np.uint64(1)


def _all_distinct(z: np.ndarray) -> bool:
    """True when no two rows of z (floats, -0.0 made +0.0, no NaN) have the same bytes, decided
    from one integer hash per row: equal rows hash equal, so distinct hashes prove the rows
    distinct; any repeated hash (a repeated row, or rarely two rows colliding) answers False and
    leaves it to the exact search. 3–5× cheaper than that search, and most of the engine's
    assistant and crash-predictor batches have no repeated row."""
    words = z.view(np.uint32 if z.dtype.itemsize == 4 else np.uint64)
    if words.shape[1] > _HASH_WEIGHTS.size:
        return False
    h = (words * _HASH_WEIGHTS[:words.shape[1]]).sum(axis=1)  # wraps modulo 2**64
    h.sort()
    return bool((h[1:] != h[:-1]).all())


def _unique_rows_numpy(flat: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    _, first, inverse = np.unique(flat, axis=0, return_index=True, return_inverse=True)
    if first.size == flat.shape[0]:
        return None
    return first, inverse.reshape(-1)
