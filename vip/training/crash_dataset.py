"""Crash-prediction windows from the tidy human-performance frame (Wang et al. 2022's recipe).

Why this shape: the predictor must learn "will this person crash within the next 0.8 s?" from
the last 1.0 s of what the engine can show it, so the windows here are exactly the engine's
crash-predictor windows (50 samples at 50 Hz, oldest → newest, features [ω, θ, d, destab]).

Rules, per trial (rows in file order):

* A *segment* is a maximal run of balancing rows (phase 3). It ends in a **crash** when the row
  after it is a crash row (phase 4); the crash time is that row's `t_s`. Reset rows (phase 1) and
  crash rows are never inside a window, so no window straddles a crash or a reset (REF's DL
  pipeline drops phase-1 rows and lets windows bridge the gap; this one does not).
* Windows start at the segment's first row and roll by `step_s` (200 ms); a window of W samples
  ending at row e is labelled positive iff the segment ends in a crash with
  t_crash − t_e ≤ horizon_s (a crash within the next 0.8 s).
* Censoring: a window of a segment that ends *without* a crash (trial end, or a reset for another
  reason) whose horizon reaches past the segment's last row has an unknown label. `censored:
  drop` (default) leaves it out; `negative` labels it 0 as Wang et al. do.
* Start padding (`pad_start`, default on): after a trial start or a reset the engine fills the
  predictor's window with the reset state (θ₀, ω = 0, d = 0), and reset angles (7°–14°) often
  lie inside the gate's 12°–15° band, so exactly those windows get evaluated. Each segment is
  therefore also windowed from its first sample on, the missing past filled with its first row
  (ω, d and the flag set to 0), as the engine does; without it the first window of a segment
  ends W−1 samples in.
* The destabilizing flag is the paper's definition on each row's own (θ, ω, d):
  `vip.sim.physics.is_destabilizing`.
* Data at another rate (200-Hz VIP files) are decimated by the whole factor to the model's rate.

Windows are stored as start offsets into one feature array (N·W·4 floats never exist at once;
the full MARS file has ~0.7 M windows), gathered batch by batch with `WindowSet.gather`.
People are split with `split_people` (held-out people; a validation share of the training
people for early stopping), stratified by proficiency when the frame has it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from vip.sim.policy import window_samples
from vip.sim.physics import is_destabilizing

PHASE_BALANCE = 3
PHASE_CRASH = 4
TRIAL_KEYS = ("subject", "day", "trial")


@dataclass(frozen=True)
class WindowSpec:
    """Window geometry in seconds (see conf/model/crash/gru.yaml)."""

    window_s: float = 1.0
    horizon_s: float = 0.8
    step_s: float = 0.2
    sample_rate_hz: float = 50.0
    censored: str = "drop"  # "drop" | "negative"
    pad_start: bool = True  # also window a segment's first second, padded as the engine pads

    @property
    def window_samples(self) -> int:
        # Same count the engine hands the crash predictor: int(window_s·rate), no extra sample.
        return window_samples(self.window_s, self.sample_rate_hz, include_current=False)

    @property
    def step_samples(self) -> int:
        return max(1, int(round(self.step_s * self.sample_rate_hz)))


@dataclass
class Segment:
    """One balancing segment: features (n, 4) [ω, θ, d, destab], times, and how it ended."""

    subject: str
    trial_id: str
    t_s: np.ndarray
    features: np.ndarray
    crash_t_s: float | None  # None: ended without a crash


def features(theta_rad: np.ndarray, omega_rad_s: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Per-sample model input [ω, θ, d, destab] in rad/s, rad, deflection, 0/1."""
    destab = is_destabilizing(theta_rad, omega_rad_s, d).astype(np.float64)
    return np.stack([omega_rad_s, theta_rad, d, destab], axis=-1)


def _decimation(t_s: np.ndarray, rate_hz: float) -> int:
    dt = np.diff(t_s)
    dt = dt[dt > 0]
    if dt.size == 0:
        return 1
    factor = (1.0 / rate_hz) / float(np.median(dt))
    k = int(round(factor))
    if k < 1 or abs(factor - k) > 0.05:
        raise ValueError(f"data sampled every {np.median(dt):.4f} s cannot be decimated to "
                         f"{rate_hz:g} Hz by a whole factor")
    return k


def segments(frame: pd.DataFrame, sample_rate_hz: float = 50.0) -> list[Segment]:
    """Balancing segments of every trial of a tidy frame (see module docstring)."""
    out: list[Segment] = []
    keys = [k for k in TRIAL_KEYS if k in frame.columns]
    for key, trial in frame.groupby(keys, sort=False, observed=True):
        phase = trial["phase"].to_numpy()
        t = trial["t_s"].to_numpy(float)
        th = trial["theta_rad"].to_numpy(float)
        om = trial["omega_rad_s"].to_numpy(float)
        d = trial["d"].to_numpy(float)
        bal = phase == PHASE_BALANCE
        if not bal.any():
            continue
        edges = np.flatnonzero(np.diff(np.concatenate([[0], bal.astype(np.int8), [0]])))
        k = _decimation(t[bal], sample_rate_hz)
        subject = str(trial["subject"].iloc[0])
        trial_id = "/".join(str(v) for v in (key if isinstance(key, tuple) else (key,)))
        for a, b in zip(edges[0::2], edges[1::2]):
            crash_t = float(t[b]) if b < len(phase) and phase[b] == PHASE_CRASH else None
            idx = np.arange(a, b)
            if k > 1:  # keep the segment's last sample, so the newest state before a crash is seen
                idx = idx[(b - 1 - idx) % k == 0]
            out.append(Segment(subject, trial_id, t[idx], features(th[idx], om[idx], d[idx]), crash_t))
    return out


@dataclass
class WindowSet:
    """Windows as (segment row offset, length W) into `feats`, plus per-window labels and ids."""

    feats: np.ndarray          # (rows, 4) float32, all segments back to back
    starts: np.ndarray         # (N,) int64 offset of each window's first row in feats
    label: np.ndarray          # (N,) float32 0/1
    subject: np.ndarray        # (N,) object
    t_end_s: np.ndarray        # (N,) time of the window's newest sample
    time_to_crash_s: np.ndarray  # (N,) t_crash − t_end (inf: the segment did not end in a crash)
    crash_id: np.ndarray       # (N,) int64 index of the segment's crash (−1: none)
    window_samples: int
    padded: np.ndarray | None = None  # (N,) bool: the window starts before its segment (start padding)

    def __len__(self) -> int:
        return len(self.starts)

    def gather(self, idx: np.ndarray | slice | None = None) -> np.ndarray:
        """The windows `idx` as an array (n, W, 4) float32."""
        s = self.starts if idx is None else self.starts[idx]
        return self.feats[s[:, None] + np.arange(self.window_samples)[None, :]]

    def subset(self, mask: np.ndarray) -> "WindowSet":
        return WindowSet(self.feats, self.starts[mask], self.label[mask], self.subject[mask],
                         self.t_end_s[mask], self.time_to_crash_s[mask], self.crash_id[mask],
                         self.window_samples, None if self.padded is None else self.padded[mask])


def build_windows(segs: list[Segment], spec: WindowSpec, step_samples: int | None = None,
                  only_near_crash: bool = False) -> WindowSet:
    """Rolling windows over segments with crash-within-horizon labels.

    step_samples overrides the rolling step (1 = every sample, for the crash-prevention
    analysis); only_near_crash keeps just the windows ending within the horizon of a crash."""
    W = spec.window_samples
    step = spec.step_samples if step_samples is None else step_samples
    eps = 1e-6
    feats, starts, label, subj, t_end, ttc, cid, padded = [], [], [], [], [], [], [], []
    offset, n_crash = 0, 0
    pad = W - 1 if spec.pad_start else 0
    for seg in segs:
        n = len(seg.t_s)
        crash = seg.crash_t_s
        this_crash = -1
        if crash is not None:
            this_crash = n_crash
            n_crash += 1
        f = seg.features
        if pad and n:
            fill = np.zeros((pad, f.shape[1]))
            fill[:, 1] = f[0, 1]  # the reset state: θ₀, ω = 0, d = 0, not destabilizing
            f = np.concatenate([fill, f])
        if n + pad >= W:
            s = np.arange(0, n + pad - W + 1, step)  # window starts in the (padded) segment
            e = s + W - 1 - pad                      # newest sample, as a row of the segment
            te = seg.t_s[e]
            if crash is not None:
                to_crash = crash - te
                y = to_crash <= spec.horizon_s + eps
                keep = y if only_near_crash else np.ones_like(y)
            else:
                to_crash = np.full(len(s), np.inf)
                y = np.zeros(len(s), dtype=bool)
                keep = np.zeros_like(y) if only_near_crash else np.ones_like(y)
                if spec.censored == "drop":
                    dt = (seg.t_s[-1] - seg.t_s[0]) / max(n - 1, 1)
                    keep &= (seg.t_s[-1] + dt) - te >= spec.horizon_s - eps
            s, e, te, to_crash, y = s[keep], e[keep], te[keep], to_crash[keep], y[keep]
            padded.append(e < W - 1)
            starts.append(offset + s)
            label.append(y.astype(np.float32))
            subj.append(np.full(len(s), seg.subject, dtype=object))
            t_end.append(te)
            ttc.append(to_crash)
            cid.append(np.full(len(s), this_crash, dtype=np.int64))
        feats.append(f.astype(np.float32))
        offset += len(f)
    cat = lambda parts, dtype: np.concatenate(parts).astype(dtype) if parts else np.zeros(0, dtype)  # noqa: E731
    return WindowSet(
        feats=np.concatenate(feats).astype(np.float32) if feats else np.zeros((0, 4), np.float32),
        starts=cat(starts, np.int64), label=cat(label, np.float32), subject=cat(subj, object),
        t_end_s=cat(t_end, np.float64), time_to_crash_s=cat(ttc, np.float64),
        crash_id=cat(cid, np.int64), window_samples=W, padded=cat(padded, bool))


def crash_subjects(segs: list[Segment]) -> np.ndarray:
    """Subject of every crash, indexed by the crash ids of `build_windows`."""
    return np.array([s.subject for s in segs if s.crash_t_s is not None], dtype=object)


def split_people(subjects, test_frac: float, val_frac: float, seed: int,
                 strata: dict | None = None) -> dict[str, str]:
    """subject → 'train' | 'val' | 'test'. Held-out people never contribute a training window.

    Within each stratum (proficiency level, when known) people are shuffled with a seeded
    generator; round(test_frac·n) go to test and round(val_frac·n) to validation, with at least
    one person in test and in validation overall when there are ≥ 3 people."""
    people = sorted({str(s) for s in subjects})
    if len(people) < 3:
        raise ValueError(f"need at least 3 people to split by person, got {len(people)}")
    rng = np.random.default_rng(seed)
    groups: dict[str, list[str]] = {}
    for p in people:
        groups.setdefault(str(strata.get(p, "")) if strata else "", []).append(p)
    out: dict[str, str] = {}
    for g in sorted(groups):
        members = list(groups[g])
        rng.shuffle(members)
        n_test = int(round(test_frac * len(members)))
        n_val = int(round(val_frac * len(members)))
        for i, p in enumerate(members):
            out[p] = "test" if i < n_test else "val" if i < n_test + n_val else "train"
    for role in ("test", "val"):  # small populations: make sure both held-out roles exist
        if role not in out.values():
            train = sorted(p for p, r in out.items() if r == "train")
            out[train[int(rng.integers(len(train)))]] = role
    return out
