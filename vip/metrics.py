"""Per-trial task metrics, the paper's score (Eq. 2) and paired assisted-vs-solo statistics.

Input is the per-step trial log of `vip.sim.log.TrialLog.to_frame()`: one row per 5-ms physics
step, angles in degrees, velocities in deg/s, d dimensionless in [−1, 1]. Row n holds the state
(θ_n, ω_n) at which the deflection d_n was executed. There are no extra reset rows: `crash` marks
the step that ended beyond the crash boundary and the next row is the reset state (`reset` True).

Exact definitions (paper defaults, `definitions="paper"`):

* Denominator of every percentage: **all physics steps of the trial** (every step executes a
  deflection, d = 0 included). This equals REF's "all rows" except that our log has no reset rows,
  so the crash-frame/reset-row artefacts of REF do not enter any metric.
* destabilizing step: d ≠ 0 and sign(d) = sign(θ) = sign(ω) at the logged state, i.e. before the
  step's joystick effect (paper Fig. 2, cyan). Recomputed from the θ, ω, d columns; it agrees
  with the engine's logged flag.
* anticipatory step: d ≠ 0, ω ≠ 0, sign(θ) = sign(d) and sign(ω) ≠ sign(d) (paper Fig. 2, red:
  "position and deflection the same sign, velocity the opposite sign").
* crashes: number of steps with `crash` True.
* recoveries, threshold T (paper: 20°): a step is *beyond* T when |θ| > T and *within* T otherwise.
  One recovery is counted at each pair of consecutive rows n, n+1 of the same trial with row n
  beyond T, row n+1 within T, row n not a crash and row n+1 not a reset state. Each excursion
  beyond T therefore ends either in exactly one recovery (its first return within T) or in a
  crash (the row after a crash is the reset state, which never counts); an excursion still open
  when the trial ends counts as neither.
* SDs are population SDs (ddof = 0); RMS ω = sqrt(mean ω²); means over all steps.
* pct_triggered: share of steps where assistance was triggered; pct_assistant: share of steps
  whose executed deflection was the assistant's suggestion (actor == 3).

REF variants (`definitions="ref"`, HITL-VIP's PyVIP flag and analysis code), which differ in
three metrics:

* destabilizing step: evaluated where PyVIP evaluates it, after the step's joystick effect
  (`vip.sim.physics.apply_joystick` under the given physics): θ' = θ + sign(sin θ)·drift (sign
  +1 at θ = 0) when d == 0 exactly, else θ' = θ (drift = `zero_input_drift_rad`: 0 in the pyvip
  preset, 0.01 rad in REF's PyVIP); ω' = ω + joystick_gain_rad_s2·dt_s·d; flag
  sign(d) = sign(θ') = sign(ω') with no d ≠ 0 clause, so d = 0 counts only if θ' = ω' = 0
  (never with a drift > 0);
* anticipatory step: θ ≠ 0 and sign(ω) ≠ sign(d) (no θ–d condition, so ordinary corrections and
  d = 0 while ω ≠ 0 count);
* recovery threshold 0.2 rad = 11.459°, with the same transition rule as above (REF's
  ``alone=True`` position-only episodes).

Everything else (crashes, moments, shares, the all-steps denominator) is the same in both.
REF's own numbers also include its initial, reset and crash-frame rows
(`vip.data.ref_trials` says how many and which).
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from functools import lru_cache
from typing import Mapping

import numpy as np
import pandas as pd
from scipy import stats

from vip.sim.physics import PhysicsParams, apply_joystick
from vip.sim.trigger import ACTOR_ASSISTANT

METRICS = (
    "crashes", "pct_destab", "pct_anticip", "mean_abs_theta_deg", "sd_theta_deg",
    "mean_abs_omega_deg_s", "sd_omega_deg_s", "rms_omega_deg_s", "mean_abs_d", "recoveries",
    "pct_triggered", "pct_assistant",
)
COUNT_METRICS = ("crashes", "recoveries")  # summed over trials by `aggregate`; the rest averaged


@dataclass(frozen=True)
class Definitions:
    """Which variant of the deflection classes and of the recovery rule to use."""

    name: str
    destabilizing: str  # "paper" (at the logged state) or "ref" (after the joystick effect)
    anticipatory: str  # "paper" or "ref"
    recovery_threshold_deg: float


DEFINITIONS = {
    "paper": Definitions("paper", "paper", "paper", 20.0),
    "ref": Definitions("ref", "ref", "ref", math.degrees(0.2)),
}


def resolve_definitions(definitions: str | Definitions) -> Definitions:
    if isinstance(definitions, Definitions):
        return definitions
    try:
        return DEFINITIONS[definitions]
    except KeyError:
        raise ValueError(f"unknown metric definitions {definitions!r}; choose {sorted(DEFINITIONS)}") from None


# ---------------------------------------------------------------------------------------------
# Deflection classes (elementwise; θ in degrees, ω in deg/s, d dimensionless)

def destabilizing(theta, omega, d, definitions: str | Definitions = "paper",
                  physics: PhysicsParams = PhysicsParams()) -> np.ndarray:
    """Destabilizing deflection: paper = d ≠ 0 with the sign of both θ and ω (pushes further
    away); REF = sign d = sign θ' = sign ω' after the step's drift and kick under `physics`
    (module docstring). Only the REF variant uses `physics` or the units."""
    defs = resolve_definitions(definitions)
    sd = np.sign(d)
    if defs.destabilizing == "ref":
        theta_rad, omega_rad_s = apply_joystick(physics, np.radians(theta), np.radians(omega),
                                                np.asarray(d, float))
        return (sd == np.sign(theta_rad)) & (sd == np.sign(omega_rad_s))
    return (sd != 0) & (sd == np.sign(theta)) & (sd == np.sign(omega))


def anticipatory(theta, omega, d, definitions: str | Definitions = "paper") -> np.ndarray:
    """Anticipatory deflection: paper = d ≠ 0, ω ≠ 0, sign θ = sign d ≠ sign ω (braking a fast
    return to upright); REF = θ ≠ 0 and sign ω ≠ sign d."""
    defs = resolve_definitions(definitions)
    sd, st, sw = np.sign(d), np.sign(theta), np.sign(omega)
    if defs.anticipatory == "ref":
        return (st != 0) & (sw != sd)
    return (sd != 0) & (sw != 0) & (st == sd) & (sw != sd)


# ---------------------------------------------------------------------------------------------
# Per-trial metrics

def _sorted_arrays(frame: pd.DataFrame) -> dict[str, np.ndarray]:
    """Columns as numpy arrays ordered by (trial, step); sorts only when needed."""
    trial = frame["trial"].to_numpy()
    step = frame["step"].to_numpy()
    dt, ds = np.diff(trial), np.diff(step)
    order = None
    if np.any(dt < 0) or np.any((dt == 0) & (ds <= 0)):
        order = np.lexsort((step, trial))
    out = {}
    for col in ("trial", "theta_deg", "omega_deg_s", "d", "crash", "reset", "triggered", "actor"):
        if col in frame.columns:
            a = frame[col].to_numpy()
            out[col] = a if order is None else a[order]
    return out


def _group_sum(codes: np.ndarray, n_groups: int, x: np.ndarray) -> np.ndarray:
    return np.bincount(codes, weights=x, minlength=n_groups)


def recovery_starts(theta_deg, same_trial_next, crash, reset_next, threshold_deg: float) -> np.ndarray:
    """Boolean per row n (length N−1): a recovery happens between row n and row n+1."""
    beyond = np.abs(theta_deg) > threshold_deg
    return beyond[:-1] & ~beyond[1:] & same_trial_next & ~crash[:-1] & ~reset_next


def per_trial(frame: pd.DataFrame, definitions: str | Definitions = "paper",
              physics: PhysicsParams = PhysicsParams()) -> pd.DataFrame:
    """Metrics of each trial of a per-step log, indexed by trial, columns `METRICS`.

    Units: angles in degrees, velocities in deg/s, percentages in % of the trial's physics steps
    (see the module docstring for every definition). `physics` is the preset the log was flown
    under; only REF's destabilizing test reads it (its joystick gain, dt and zero-input drift).
    pct_triggered / pct_assistant are NaN if the log has no `triggered` / `actor` column.
    Vectorised: group sums with numpy.bincount."""
    defs = resolve_definitions(definitions)
    if len(frame) == 0:
        return pd.DataFrame(columns=list(METRICS), index=pd.Index([], name="trial"), dtype=float)
    a = _sorted_arrays(frame)
    trial = a["trial"]
    new_trial = np.empty(trial.size, dtype=bool)
    new_trial[0] = True
    new_trial[1:] = trial[1:] != trial[:-1]
    codes = np.cumsum(new_trial) - 1
    trials = trial[new_trial]
    G = trials.size
    n = np.bincount(codes, minlength=G).astype(float)

    theta, omega, d = (a[c].astype(float) for c in ("theta_deg", "omega_deg_s", "d"))
    crash = a["crash"].astype(bool)
    reset = a["reset"].astype(bool) if "reset" in a else np.zeros(trial.size, bool)

    def mean(x):
        return _group_sum(codes, G, x) / n

    def pop_sd(x):
        dev = x - mean(x)[codes]
        return np.sqrt(mean(dev * dev))

    rec = recovery_starts(theta, ~new_trial[1:], crash, reset[1:], defs.recovery_threshold_deg)
    out = {
        "crashes": _group_sum(codes, G, crash.astype(float)),
        "pct_destab": 100.0 * mean(destabilizing(theta, omega, d, defs, physics).astype(float)),
        "pct_anticip": 100.0 * mean(anticipatory(theta, omega, d, defs).astype(float)),
        "mean_abs_theta_deg": mean(np.abs(theta)),
        "sd_theta_deg": pop_sd(theta),
        "mean_abs_omega_deg_s": mean(np.abs(omega)),
        "sd_omega_deg_s": pop_sd(omega),
        "rms_omega_deg_s": np.sqrt(mean(omega * omega)),
        "mean_abs_d": mean(np.abs(d)),
        "recoveries": _group_sum(codes[:-1], G, rec.astype(float)),
        "pct_triggered": (100.0 * mean(a["triggered"].astype(float)) if "triggered" in a
                          else np.full(G, np.nan)),
        "pct_assistant": (100.0 * mean((a["actor"] == ACTOR_ASSISTANT).astype(float)) if "actor" in a
                          else np.full(G, np.nan)),
    }
    return pd.DataFrame(out, index=pd.Index(trials, name="trial"), columns=list(METRICS))


def aggregate(per_trial_df: pd.DataFrame) -> dict[str, float]:
    """Cell-level values, the paper's Table 1 convention: crashes and recoveries summed over the
    trials, every other metric averaged over them.

    NaN (a metric a trial has no value for): an average is over the trials that have one; a sum
    is NaN if any trial lacks its count, since a total over fewer trials would read as fewer
    crashes; a metric no trial has is NaN (never 0)."""
    out = {}
    for col in per_trial_df.columns:
        x = per_trial_df[col].astype(float)
        if col in COUNT_METRICS:
            out[col] = float(x.sum(skipna=False)) if len(x) else float("nan")
        else:
            out[col] = float(x.mean())
    return out


# ---------------------------------------------------------------------------------------------
# Score (paper Eq. 2)

def score(per_task: Mapping | pd.Series, max_recoveries: float, max_crashes: float,
          crash_scale: float = 90.0):
    """Paper Eq. 2 for one task (or row-wise for a DataFrame of tasks):

        s = (60 − μ|θ|)/60 + (1 − C/90) + (1 − pD/100) + pA/100 + (R/max_R − C/max_C)

    μ|θ| in degrees (`mean_abs_theta_deg`), C = crashes and R = recoveries summed over the task,
    pD / pA = `pct_destab` / `pct_anticip` in %. max_R, max_C are the largest R and C in the
    compared data; 90 is the task length in seconds (3 × 30 s), so C/90 is crashes per second.
    If max_R (max_C) is 0, every R (C) in the data is 0 and its ratio term is taken as 0.
    Higher is better."""
    R, C = per_task["recoveries"], per_task["crashes"]
    if max_recoveries < 0 or max_crashes < 0:
        raise ValueError("max_recoveries and max_crashes must be >= 0")
    if np.any(np.asarray(R) > max_recoveries) or np.any(np.asarray(C) > max_crashes):
        raise ValueError("recoveries/crashes exceed the given maxima of the data")
    r_term = R / max_recoveries if max_recoveries > 0 else 0.0 * R
    c_term = C / max_crashes if max_crashes > 0 else 0.0 * C
    s = ((60.0 - per_task["mean_abs_theta_deg"]) / 60.0 + (1.0 - C / crash_scale)
         + (1.0 - per_task["pct_destab"] / 100.0) + per_task["pct_anticip"] / 100.0
         + (r_term - c_term))
    return float(s) if np.ndim(s) == 0 else s


# ---------------------------------------------------------------------------------------------
# Paired statistics (assisted − solo, trials paired by common random numbers)

def cohens_dz(diff) -> float:
    """Standardised mean paired difference: mean(diff) / SD(diff, ddof=1); NaN if n < 2 or SD = 0."""
    diff = np.asarray(diff, float)
    if diff.size < 2:
        return float("nan")
    sd = diff.std(ddof=1)
    return float(diff.mean() / sd) if sd > 0 else float("nan")


def bootstrap_ci(diff, seed: int = 0, n_resamples: int = 2000, level: float = 0.95) -> tuple[float, float]:
    """Percentile bootstrap CI of the mean paired difference, resampling trials with
    replacement from `numpy.random.default_rng(seed)` (same resamples for equal n)."""
    diff = np.asarray(diff, float)
    if diff.size == 0:
        return float("nan"), float("nan")
    means = diff[_resamples(seed, n_resamples, diff.size)].mean(axis=1)
    alpha = 100.0 * (1.0 - level) / 2.0
    lo, hi = np.percentile(means, [alpha, 100.0 - alpha])
    return float(lo), float(hi)


@lru_cache(maxsize=64)
def _resamples(seed: int, n_resamples: int, n: int) -> np.ndarray:
    """The bootstrap's resampled trial indices for n pairs: a function of (seed, n_resamples, n)
    alone, so drawn once per report for each n instead of once per metric and cell (read-only)."""
    idx = np.random.default_rng(seed).integers(0, n, size=(n_resamples, n))
    idx.flags.writeable = False
    return idx


def paired_t_p(a: np.ndarray, b: np.ndarray) -> tuple[float, str]:
    """Paired two-tailed t-test p of a − b (NaN with a note when n < 2 or the differences are constant)."""
    diff = a - b
    if diff.size < 2:
        return float("nan"), "t: n < 2"
    if np.all(diff == diff[0]):
        return float("nan"), "t: differences constant (SD 0)"
    return float(stats.ttest_rel(a, b).pvalue), ""


def paired_t_ps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """`paired_t_p(a[:, j], b[:, j])[0]` for every column j of two (trials, metrics) arrays, each
    over the trials where neither value is NaN, exactly (bit for bit): the columns without a NaN
    in one vectorised t-test over contiguous rows (numpy then sums each row as it sums a 1-D
    array), 12× faster than one call per column (a cell's differences, vip.baseline)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    ok = ~(np.isnan(a) | np.isnan(b))
    out = np.full(a.shape[1], np.nan)
    diff = a - b
    whole = ok.all(axis=0) & (a.shape[0] >= 2) & ~np.all(diff == diff[:1], axis=0)
    if whole.any():
        with np.errstate(all="ignore"):
            out[whole] = stats.ttest_rel(np.ascontiguousarray(a[:, whole].T), np.ascontiguousarray(b[:, whole].T),
                                         axis=1).pvalue
    for j in np.flatnonzero(~whole & ~ok.all(axis=0)):  # the trials a NaN leaves, column by column
        out[j] = paired_t_p(a[ok[:, j], j], b[ok[:, j], j])[0]
    return out


def _wilcoxon_p(diff: np.ndarray) -> tuple[float, str]:
    if diff.size < 2:
        return float("nan"), "wilcoxon: n < 2"
    if np.all(diff == 0):
        return float("nan"), "wilcoxon: all differences zero"
    key = _signed_ranks(diff)
    if key not in _WILCOXON_P:
        n_zero, signed = key
        ranks = [r for _, r in signed]
        if diff.size <= PERMUTATION_MAX_N and (n_zero > 0 or len(set(ranks)) < len(ranks)):
            _WILCOXON_P[key] = _sign_flip_p(signed)
        else:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                _WILCOXON_P[key] = float(stats.wilcoxon(diff).pvalue)
    return _WILCOXON_P[key], ""


# scipy.stats.wilcoxon's p (zero differences dropped) is a function of the signed midranks of the
# nonzero differences and the number of zeros alone: its exact, permutation and normal branches
# all read the ranks, never the values, and their sums of half-integer ranks are exact in floating
# point. A report asks ~9000 times, mostly about count metrics with repeating rank patterns: one
# answer per pattern serves every other difference vector of that pattern.
_WILCOXON_P: dict[tuple, float] = {}
# With ties or zeros and at most this many pairs, scipy's default is its permutation test over all
# 2^n sign flips, which calls its statistic once per flip (~0.4 s a pattern, ~4 min for a quick
# report's sensitivity tables); `_sign_flip_p` counts the same null distribution at once.
PERMUTATION_MAX_N = 13


def _signed_ranks(diff: np.ndarray) -> tuple:
    nonzero = diff[diff != 0]
    ranks = stats.rankdata(np.abs(nonzero))
    return len(diff) - len(nonzero), tuple(sorted(zip(np.sign(nonzero).tolist(), ranks.tolist())))


def _sign_flip_p(signed: tuple) -> float:
    """scipy.stats.wilcoxon's two-sided p by its permutation branch, counted exactly: the statistic
    is R+ (the sum of the positive differences' midranks); its null distribution is R+ under all
    2^n sign flips, p = min(2·min(P(R+ ≤ observed), P(R+ ≥ observed)), 1). A zero stays zero
    under a flip, so the zeros multiply every count and the total alike (by a power of two: the
    float division is the same) and only the k nonzero differences are enumerated. Twice the
    midranks are integers, so the counts are exact; scipy's relative tolerance (100 ε·R+) is
    below the 0.5 that separates two values of R+, so it changes no count."""
    twice = np.array([round(2 * r) for _, r in signed], dtype=np.int64)
    observed = int(sum(t for (sign, _), t in zip(signed, twice) if sign > 0))
    k = twice.size
    bits = (np.arange(2 ** k, dtype=np.int64)[:, None] >> np.arange(k, dtype=np.int64)) & 1
    null = bits @ twice  # R+ (doubled) of every subset of the nonzero differences made positive
    less = int(np.count_nonzero(null <= observed)) / 2 ** k
    greater = int(np.count_nonzero(null >= observed)) / 2 ** k
    return float(min(min(less, greater) * 2, 1.0))


def paired_differences(assisted: pd.DataFrame, solo: pd.DataFrame, seed: int = 0,
                       n_resamples: int = 2000) -> pd.DataFrame:
    """Assisted − solo per metric over trials paired by index (trial i of both cells shares its
    initial state and noise draws).

    Columns: mean_assisted, mean_solo, mean_diff (assisted − solo; negative = fewer/lower),
    t_p (paired two-tailed t-test, = scipy.stats.ttest_rel), wilcoxon_p (signed-rank,
    scipy.stats.wilcoxon defaults: zero differences dropped), cohens_dz, ci_low / ci_high
    (seeded bootstrap 95 % CI of mean_diff), n (pairs without NaN), note (why a p is NaN).
    Rows: the metrics present in both frames, in `assisted`'s column order.
    A trial with NaN on either side drops out of that metric's pairs only, so every statistic of
    the metric (the two means included) is over the same n pairs; with n < 2 the p-values are
    NaN, with n = 0 every statistic is."""
    if not assisted.index.sort_values().equals(solo.index.sort_values()):
        raise ValueError("assisted and solo must contain the same trials (paired by index)")
    solo = solo.loc[assisted.index]
    cols = [c for c in assisted.columns if c in solo.columns]
    t_ps = paired_t_ps(assisted[cols].to_numpy(float), solo[cols].to_numpy(float))  # all metrics at once
    rows = {}
    for col, t_p in zip(cols, t_ps):
        a, b = assisted[col].to_numpy(float), solo[col].to_numpy(float)
        ok = ~(np.isnan(a) | np.isnan(b))
        a, b = a[ok], b[ok]
        diff = a - b
        t_note = ("t: n < 2" if diff.size < 2 else
                  "t: differences constant (SD 0)" if np.all(diff == diff[0]) else "")  # paired_t_p's notes
        w_p, w_note = _wilcoxon_p(diff)
        lo, hi = bootstrap_ci(diff, seed=seed, n_resamples=n_resamples)
        rows[col] = {
            "mean_assisted": a.mean() if a.size else np.nan,
            "mean_solo": b.mean() if b.size else np.nan,
            "mean_diff": diff.mean() if diff.size else np.nan,
            "t_p": t_p, "wilcoxon_p": w_p, "cohens_dz": cohens_dz(diff),
            "ci_low": lo, "ci_high": hi, "n": int(diff.size),
            "note": "; ".join(x for x in (t_note, w_note) if x),
        }
    out = pd.DataFrame.from_dict(rows, orient="index")
    out.index.name = "metric"
    return out


def holm(pvalues):
    """Holm–Bonferroni adjusted p-values (step-down, monotone, capped at 1).

    NaN entries stay NaN and do not count towards the number of tests m. Returns the input's
    type: a Series keeps its index, anything else becomes a numpy array."""
    p = np.asarray(pvalues, dtype=float)
    adj = np.full(p.shape, np.nan)
    ok = np.flatnonzero(~np.isnan(p))
    m = ok.size
    if m:
        order = ok[np.argsort(p[ok], kind="stable")]
        scaled = (m - np.arange(m)) * p[order]
        adj[order] = np.minimum(1.0, np.maximum.accumulate(scaled))
    if isinstance(pvalues, pd.Series):
        return pd.Series(adj, index=pvalues.index, name=pvalues.name)
    return adj
