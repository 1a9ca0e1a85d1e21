"""Assisted − solo over paired trials: the study's Table 3, its ranking and pooled tests.

Input is the report's per-trial frame: one row per (cell, trial) with the columns `pilot`,
`assistant` (`none` = solo), `baseline_key` (the resume key of the pilot's solo cell), `trial`
(index; trial i of every cell of a pilot shares its initial state and noise draws) and the
metrics of `vip.metrics.per_trial`. Differences are assisted − solo: negative = fewer / lower.
"""
from __future__ import annotations

import pandas as pd

from vip import metrics

TABLE_METRICS = ["crashes", "pct_destab", "mean_abs_theta_deg", "sd_theta_deg", "mean_abs_omega_deg_s",
                 "rms_omega_deg_s"]
PAIR_KEY = ["baseline_key", "trial"]


def solo_trials(trials: pd.DataFrame) -> pd.DataFrame:
    """The solo rows' TABLE_METRICS indexed by PAIR_KEY: every assisted trial's partner."""
    return trials.loc[trials["assistant"] == "none", [*PAIR_KEY, *TABLE_METRICS]].set_index(PAIR_KEY)


def paired_trials(trials: pd.DataFrame, assisted: pd.DataFrame,
                  solo: pd.DataFrame | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The assisted trial rows given and their solo partners (same baseline cell, same trial
    index), as two frames of TABLE_METRICS indexed 0..n-1 in the same order; rows without a
    partner are dropped. The rows may span several pilots (a pooled test). `solo`:
    `solo_trials(trials)`, when the caller pairs many cells of the same trials."""
    solo = solo_trials(trials) if solo is None else solo
    at = solo.index.get_indexer(pd.MultiIndex.from_frame(assisted[PAIR_KEY]))  # −1: no solo partner
    has = at >= 0
    a = assisted.loc[has, TABLE_METRICS].reset_index(drop=True)
    s = solo.iloc[at[has]].reset_index(drop=True)
    return a, s


def table3(trials: pd.DataFrame) -> pd.DataFrame:
    """Long table: pilot, assistant, metric, diff (assisted − solo aggregates: crashes summed
    over the trials, the rest averaged) and the paired stats of `vip.metrics.paired_differences`,
    with `t_p_holm` corrected per metric across all cells."""
    rows = []
    solo = solo_trials(trials)
    for (pilot, assistant), g in trials[trials["assistant"] != "none"].groupby(["pilot", "assistant"]):
        a, s = paired_trials(trials, g, solo)
        if a.empty:
            continue
        stats = metrics.paired_differences(a, s)
        agg_a, agg_s = metrics.aggregate(a), metrics.aggregate(s)
        for m in TABLE_METRICS:
            st = stats.loc[m]
            rows.append({"pilot": pilot, "assistant": assistant, "metric": m, "assisted": agg_a[m],
                         "solo": agg_s[m], "diff": agg_a[m] - agg_s[m], "mean_trial_diff": st["mean_diff"],
                         "t_p": st["t_p"], "wilcoxon_p": st["wilcoxon_p"], "cohens_dz": st["cohens_dz"],
                         "ci_low": st["ci_low"], "ci_high": st["ci_high"], "n": st["n"]})
    out = pd.DataFrame(rows)
    if not out.empty:
        out["t_p_holm"] = out.groupby("metric")["t_p"].transform(lambda p: metrics.holm(p.to_numpy()))
    return out


def first_trials(trials: pd.DataFrame, n: int) -> pd.DataFrame:
    """Only trials 0..n-1 of every cell: the same study at n trials per cell (trials pair by
    index, so these are the trials a run with trial.n_trials=n would have flown)."""
    return trials[trials["trial"] < n]


def trials_per_cell(t3: pd.DataFrame) -> str:
    """The trial pairs per cell of a Table 3 as text: "30", or "28–30" when cells differ."""
    n = t3["n"] if len(t3) else pd.Series(dtype=int)
    return "?" if n.empty else (f"{int(n.min())}" if n.min() == n.max() else f"{int(n.min())}–{int(n.max())}")


def ranking(t3: pd.DataFrame, alpha: float) -> pd.DataFrame:
    """Assistants ordered by mean crash difference over pilots, then % destab, then mean |θ|;
    `n_significant_holm` counts each assistant's cells with Holm p < alpha."""
    wide = t3.pivot_table(index="assistant", columns="metric", values="diff", aggfunc="mean")
    wide = wide.sort_values(["crashes", "pct_destab", "mean_abs_theta_deg"])
    wide.insert(0, "rank", range(1, len(wide) + 1))
    wide["n_significant_holm"] = t3[t3["t_p_holm"] < alpha].groupby("assistant").size().reindex(wide.index).fillna(0)
    return wide


def pooled(trials: pd.DataFrame, assistant: str, pilots: list[str]) -> pd.DataFrame:
    """`vip.metrics.paired_differences` of one assistant over the trials of several pilots
    pooled (each trial paired with its own pilot's solo trial): one row per metric."""
    rows = trials[(trials["assistant"] == assistant) & trials["pilot"].isin(pilots)]
    a, s = paired_trials(trials, rows)
    return metrics.paired_differences(a, s)
