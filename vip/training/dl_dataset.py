"""Windowed training data for the deflection regressors, at the data's own sample rate.

Why this shape: a model acts in the engine at its training rate on the last `n_steps` samples
(`vip.sim.policy.window_samples(window_s, rate)`: 0 s → 1, 0.2 s at 50 Hz → 11), so the
windows here are cut from the recordings at the same rate and with the same layout —
[θ rad, ω rad/s, d VIP sign] per sample, oldest → newest — and the target is the deflection
`n_future` samples after the window's newest one (`max(1, round(future_s·rate))`: "next sample"
by default, 5 samples = 0.1 s ahead at 50 Hz).

Rules (the fixes of REF's pipeline):

* A **segment** is a maximal run of balancing rows (phase 3) of one trial. Windows and their
  targets never leave their segment, so they never cross a crash (phase 4) or a reset
  (phase 1) — REF dropped reset rows and let windows bridge the gap.
* A window that would start before its segment is **edge-padded** with the segment's first
  sample, as the engine fills a policy's window with the reset state after a reset
  (`pad="none"` drops those windows instead).
* The split is **by trial**, within each participant, into train / validation / test with a
  seeded permutation; validation (early stopping) and test (reported MAE/RMSE) are disjoint —
  REF used its test trials for both.

Memory: windows are never materialised for the whole data set. Each segment is stored once,
front-padded by n_steps − 1 copies of its first row, and `numpy.lib.stride_tricks.
sliding_window_view` gives a zero-copy (rows, n_steps, 3) view; a batch of windows is one fancy
index into that view.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.lib.stride_tricks import sliding_window_view

from vip.models.dl_common import FEATURES
from vip.sim.policy import window_samples

PHASE_BALANCE = 3
SUBSETS: dict[str, tuple[str, ...]] = {
    "good": ("Good",),
    "med": ("Medium",),
    "bad": ("Bad",),
    "good_med": ("Good", "Medium"),
    "good_med_bad": ("Good", "Medium", "Bad"),
}
TRIAL_KEYS = ("subject", "day", "trial")
SPLITS = ("train", "validation", "test")


def future_samples(future_s: float, sample_rate_hz: float) -> int:
    """Samples between the window's newest sample and the target (at least 1: the next one)."""
    return max(1, int(round(future_s * sample_rate_hz)))


def sample_rate_of(frame: pd.DataFrame) -> float:
    """The recording's rate (Hz) from the median time step inside trials (50 MARS, 200 VIP)."""
    t = frame["t_s"].to_numpy(float)
    same = _trial_codes(frame)
    dt = np.diff(t)[(same[1:] == same[:-1])]
    dt = dt[dt > 0]
    if dt.size == 0:
        raise ValueError("cannot infer the sample rate: no two samples of one trial")
    return float(round(1.0 / float(np.median(dt)), 6))


def _trial_codes(frame: pd.DataFrame) -> np.ndarray:
    """One integer per contiguous run of rows of one (subject, day, trial), from 0 (the loaders
    and `make_splits` keep each trial's rows together, so a run is a trial)."""
    n = len(frame)
    change = np.zeros(n, dtype=bool)
    if n:
        change[0] = True
    for col in TRIAL_KEYS:
        if col not in frame.columns:
            continue
        v = frame[col]
        v = v.cat.codes.to_numpy() if isinstance(v.dtype, pd.CategoricalDtype) else v.to_numpy()
        change[1:] |= v[1:] != v[:-1]
    return np.cumsum(change) - 1


def trial_table(frame: pd.DataFrame) -> pd.DataFrame:
    """(subject, day, trial) of each run of `_trial_codes`, indexed by run code."""
    codes = _trial_codes(frame)
    first = np.flatnonzero(np.r_[True, codes[1:] != codes[:-1]]) if codes.size else np.zeros(0, int)
    t = frame.iloc[first][list(TRIAL_KEYS)].reset_index(drop=True)
    t["subject"] = t["subject"].astype(str)
    return t


def contiguous_trials(frame: pd.DataFrame) -> pd.DataFrame:
    """The frame with each trial's rows together (sorted only if they are not already)."""
    if trial_table(frame).duplicated().any():
        return frame.sort_values(list(TRIAL_KEYS) + ["t_s"], kind="stable")
    return frame


def select_subset(frame: pd.DataFrame, subset: str, people_per_group: int | None = None) -> pd.DataFrame:
    """Rows of the people whose proficiency is in the subset (optionally the first N per group,
    in order of appearance: the VIP twins use 3 people per group)."""
    if subset not in SUBSETS:
        raise ValueError(f"subset={subset!r}: expected one of {', '.join(SUBSETS)}")
    if "proficiency" not in frame.columns:
        raise ValueError("the frame has no 'proficiency' column: load it with its proficiency file")
    levels = SUBSETS[subset]
    keep = frame["proficiency"].isin(levels).to_numpy().copy()
    if people_per_group is not None:
        people = (frame.loc[keep, ["subject", "proficiency"]].astype(str)
                  .drop_duplicates("subject", keep="first"))
        chosen = people.groupby("proficiency", sort=False).head(int(people_per_group))["subject"]
        keep &= frame["subject"].astype(str).isin(set(chosen)).to_numpy()
    out = frame.loc[keep]
    if out.empty:
        raise ValueError(f"subset={subset!r}: no rows with proficiency in {levels}")
    return out


def split_trials(frame: pd.DataFrame, validation_fraction: float = 0.1, test_fraction: float = 0.1,
                 seed: int = 0) -> dict[str, set[tuple]]:
    """Trials (subject, day, trial) → train / validation / test, per participant.

    Each participant's trials are permuted with a generator seeded by (seed, participant index
    in sorted order); the first round(test·n) are test, the next round(validation·n) validation
    (each at least 1 when the participant has ≥ 3 trials), the rest train. If a split is still
    empty (participants with 1–2 trials), one whole training trial is moved into it."""
    trials = trial_table(frame).drop_duplicates()
    out: dict[str, set[tuple]] = {s: set() for s in SPLITS}
    for k, (subject, group) in enumerate(sorted(trials.groupby("subject"), key=lambda g: str(g[0]))):
        keys = sorted((str(s), int(d), int(t)) for s, d, t in group.itertuples(index=False, name=None))
        n = len(keys)
        rng = np.random.default_rng(np.random.SeedSequence(entropy=int(seed), spawn_key=(k,)))
        order = rng.permutation(n)
        n_test = int(round(test_fraction * n))
        n_val = int(round(validation_fraction * n))
        if n >= 3:
            n_test, n_val = max(n_test, 1 if test_fraction > 0 else 0), max(n_val, 1 if validation_fraction > 0 else 0)
        for j, i in enumerate(order):
            split = "test" if j < n_test else "validation" if j < n_test + n_val else "train"
            out[split].add(keys[i])
    # Few trials per participant (quick data): move whole trials from train until every split
    # that should exist has one, drawn with the same seed.
    rng = np.random.default_rng(np.random.SeedSequence(entropy=int(seed), spawn_key=(10**6,)))
    for split, frac in (("test", test_fraction), ("validation", validation_fraction)):
        if frac > 0 and not out[split] and len(out["train"]) >= 2:
            pool = sorted(out["train"])
            moved = pool[int(rng.integers(len(pool)))]
            out["train"].discard(moved)
            out[split].add(moved)
    return out


@dataclass
class Windows:
    """Windows of one split: `view[anchors[i]]` is window i (n_steps, 3), `targets[i]` its target."""

    view: np.ndarray          # (rows, n_steps, 3) zero-copy view of the padded segment store
    anchors: np.ndarray       # int64 (N,)
    targets: np.ndarray       # float32 (N,)
    last_rows: np.ndarray     # int64 (N,) index (into the source frame order) of each window's newest row
    n_steps: int
    n_future: int

    def __len__(self) -> int:
        return int(self.anchors.size)

    def windows(self, idx=None) -> np.ndarray:
        """Materialise windows `idx` (all if None) as a float32 array (len, n_steps, 3)."""
        a = self.anchors if idx is None else self.anchors[idx]
        return np.ascontiguousarray(self.view[a])

    def subsample(self, max_samples: int | None, rng: np.random.Generator) -> "Windows":
        """At most max_samples windows, drawn without replacement (order kept)."""
        if max_samples is None or len(self) <= max_samples:
            return self
        keep = np.sort(rng.choice(len(self), size=int(max_samples), replace=False))
        return Windows(self.view, self.anchors[keep], self.targets[keep], self.last_rows[keep],
                       self.n_steps, self.n_future)


def _balancing_rows(frame: pd.DataFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(trial code, is a balancing row, predecessor is a balancing row of the same trial) per row;
    a balancing segment starts where the second is true and the third false."""
    trial = _trial_codes(frame)
    ok = frame["phase"].to_numpy() == PHASE_BALANCE
    prev_ok = np.zeros(len(frame), dtype=bool)
    prev_ok[1:] = ok[:-1] & (trial[1:] == trial[:-1])
    return trial, ok, prev_ok


def build_windows(frame: pd.DataFrame, n_steps: int, n_future: int = 1, pad: str = "edge"
                  ) -> tuple[Windows, np.ndarray]:
    """Every valid window of the frame (rows in time order within each trial).

    Returns the windows and, per window, the integer code of its trial (order of first
    appearance, see `trial_index`), for splitting."""
    if n_steps < 1 or n_future < 1:
        raise ValueError("n_steps and n_future must be ≥ 1")
    if pad not in ("edge", "none"):
        raise ValueError(f"pad={pad!r}: expected 'edge' or 'none'")
    data = frame[list(FEATURES)].to_numpy(np.float32)
    if not np.isfinite(data).all():
        raise ValueError("non-finite θ, ω or d in the training frame")
    trial, ok, prev_ok = _balancing_rows(frame)
    n = len(frame)
    starts = np.flatnonzero(ok & ~prev_ok)
    next_ok = np.zeros(n, dtype=bool)
    next_ok[:-1] = ok[1:] & (trial[1:] == trial[:-1])
    ends = np.flatnonzero(ok & ~next_ok) + 1        # exclusive
    lengths = ends - starts
    P = n_steps - 1
    # padded store: segment s occupies [offset_s, offset_s + P + L_s); its first P rows repeat row starts[s]
    padded_len = lengths + P
    offsets = np.concatenate([[0], np.cumsum(padded_len)[:-1]]).astype(np.int64)
    total = int(padded_len.sum())
    seg_of = np.repeat(np.arange(starts.size), padded_len)
    local = np.arange(total) - np.repeat(offsets, padded_len)       # position inside the padded block
    src = starts[seg_of] + np.maximum(local - P, 0)
    store = data[src] if total else np.zeros((0, 3), np.float32)
    if total < n_steps:
        store = np.concatenate([store, np.zeros((n_steps - total, 3), np.float32)])
    view = sliding_window_view(store, n_steps, axis=0).transpose(0, 2, 1)   # (rows, n_steps, 3)
    # anchors: window j of segment s ends at segment row j (padded position offset_s + P + j)
    n_anchor = np.maximum(lengths - n_future, 0)
    first_j = np.zeros_like(n_anchor) if pad == "edge" else np.minimum(P, n_anchor)
    count = n_anchor - first_j
    seg = np.repeat(np.arange(starts.size), count)
    j = np.arange(int(count.sum())) - np.repeat(np.concatenate([[0], np.cumsum(count)[:-1]]), count) \
        + np.repeat(first_j, count)
    anchors = (offsets[seg] + j).astype(np.int64)        # view index = window start in the store
    last_rows = (starts[seg] + j).astype(np.int64)
    targets = data[last_rows + n_future, 2].astype(np.float32)
    return Windows(view, anchors, targets, last_rows, n_steps, n_future), trial[last_rows]


def decimate(frame: pd.DataFrame, every: int) -> pd.DataFrame:
    """Every `every`-th balancing row of each balancing segment (counted from the segment's first
    row), every other row kept: segment boundaries (trial starts, crashes, resets) stay where they
    were, so windows still never cross one. `every` = 1 returns the frame."""
    if every < 1:
        raise ValueError(f"every={every!r}: expected a whole number ≥ 1")
    if every == 1:
        return frame
    _, ok, prev_ok = _balancing_rows(frame)
    n = len(frame)
    start = ok & ~prev_ok
    seg_start_row = np.maximum.accumulate(np.where(start, np.arange(n), 0))
    keep = ~ok | ((np.arange(n) - seg_start_row) % every == 0)
    return frame.loc[keep]


def trial_index(frame: pd.DataFrame) -> list[tuple]:
    """(subject, day, trial) of each trial code returned by `build_windows`."""
    return [(s, int(d), int(t)) for s, d, t in trial_table(frame).itertuples(index=False, name=None)]


def first_trials(frame: pd.DataFrame, per_person: int | None) -> pd.DataFrame:
    """Only each person's first `per_person` trials (by day, trial): the quick profile's cut."""
    if per_person is None:
        return frame
    t = trial_table(frame)
    t["rank"] = t.sort_values(["day", "trial"]).groupby("subject").cumcount()
    keep_run = (t["rank"] < int(per_person)).to_numpy()
    return frame.loc[keep_run[_trial_codes(frame)]]


@dataclass
class DatasetSpec:
    """What a model is trained on (all in the model config)."""

    window_s: float = 0.0
    future_s: float = 0.0
    subset: str = "good"
    people_per_group: int | None = None
    max_trials_per_person: int | None = None
    validation_fraction: float = 0.1
    test_fraction: float = 0.1
    pad: str = "edge"
    sample_rate_hz: float | None = None  # train at this rate (decimating the data); None: the data's own


def make_splits(frame: pd.DataFrame, spec: DatasetSpec, seed: int = 0,
                sample_rate_hz: float | None = None) -> tuple[dict[str, Windows], float]:
    """Subset → [decimation] → windows → trial split. Returns ({split: Windows}, the windows' rate in Hz)."""
    rate = sample_rate_hz or sample_rate_of(frame)
    sub = contiguous_trials(select_subset(frame, spec.subset, spec.people_per_group))
    sub = first_trials(sub, spec.max_trials_per_person)
    if spec.sample_rate_hz is not None and abs(spec.sample_rate_hz - rate) > 1e-9:
        every = rate / spec.sample_rate_hz
        if every < 1 - 1e-9 or abs(every - round(every)) > 1e-6:
            raise ValueError(f"sample_rate_hz={spec.sample_rate_hz:g}: expected the data's rate ({rate:g} Hz) "
                             "divided by a whole number")
        sub, rate = decimate(sub, int(round(every))), float(spec.sample_rate_hz)
    n_steps = window_samples(spec.window_s, rate)
    n_future = future_samples(spec.future_s, rate)
    win, codes = build_windows(sub, n_steps, n_future, spec.pad)
    keys = trial_index(sub)
    parts = split_trials(sub, spec.validation_fraction, spec.test_fraction, seed)
    out = {}
    for name in SPLITS:
        member = np.array([k in parts[name] for k in keys], dtype=bool)
        m = member[codes] if codes.size else np.zeros(0, bool)
        out[name] = Windows(win.view, win.anchors[m], win.targets[m], win.last_rows[m], n_steps, n_future)
    return out, rate


def input_statistics(w: Windows, max_rows: int = 200_000, seed: int = 0, residual: bool = False
                     ) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Per-feature mean/SD of the training inputs (newest sample of each window — the windows
    overlap, so that is every training row once) and mean/SD of the targets (of the change from
    the newest deflection when `residual`)."""
    rng = np.random.default_rng(seed)
    idx = np.arange(len(w)) if len(w) <= max_rows else rng.choice(len(w), max_rows, replace=False)
    newest = w.view[w.anchors[idx], -1, :].astype(np.float64)
    t = w.targets[idx].astype(np.float64)
    if residual:
        t = t - newest[:, 2]
    return newest.mean(0), newest.std(0), float(t.mean()), float(t.std())
