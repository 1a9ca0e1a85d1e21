"""Table 3 from a real per-trial frame: 2 synthetic people × (solo + 3 assistants), 8 trials each.

The frame is what `vip.report.per_trial_table` reads from the store (per-trial metrics of every
cell with pilot, assistant and baseline key), built here straight from engine logs. Every number
of the tables is recomputed by hand: sums and means, paired t-tests, Holm per metric across all
cells, the '*' marks and the ranking.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from vip import metrics, report
from vip.data.synthetic import human_pilot
from vip.policies.analytic import PDAssistant
from vip.sim.engine import TrialParams, simulate_cells
from vip.sim.physics import PhysicsParams

PILOTS = ("human_bad", "human_medium")
N_TRIALS = 8


@pytest.fixture(scope="module")
def trials() -> pd.DataFrame:
    assistants = {"none": None, "pd": PDAssistant(), "pd_firm": PDAssistant(kp=0.6, kd=0.25, name="pd_firm")}
    frames = []
    for name in PILOTS:
        trial = TrialParams(n_trials=N_TRIALS, duration_s=15.0, seed=3, follow="lagged")
        logs = simulate_cells(PhysicsParams(), trial,
                              human_pilot(name.split("_")[1], 0), list(assistants.values()))
        for assistant, log in zip(assistants, logs):
            pt = metrics.per_trial(log.to_frame()).reset_index()
            pt["pilot"], pt["assistant"], pt["baseline_key"] = name, assistant, f"key-{name}"
            frames.append(pt)
    out = pd.concat(frames, ignore_index=True)
    # a third "assistant" whose trials are the solo ones: every difference 0, so no p-value
    copy = out[out["assistant"] == "none"].assign(assistant="same_as_solo")
    return pd.concat([out, copy], ignore_index=True)


@pytest.fixture(scope="module")
def t3(trials) -> pd.DataFrame:
    return report.table3(trials)


def _cell(trials, pilot, assistant):
    return trials[(trials["pilot"] == pilot) & (trials["assistant"] == assistant)].set_index("trial").sort_index()


def _holm_by_hand(p: list[float]) -> list[float]:
    """Step-down Holm over the finite p-values; NaN stays NaN."""
    idx = [i for i, x in enumerate(p) if not math.isnan(x)]
    m, out, running = len(idx), [math.nan] * len(p), 0.0
    for rank, i in enumerate(sorted(idx, key=lambda i: p[i])):
        running = max(running, min(1.0, (m - rank) * p[i]))
        out[i] = running
    return out


def test_one_row_per_pilot_assistant_and_metric(t3):
    assert len(t3) == len(PILOTS) * 3 * len(report.TABLE_METRICS)
    assert set(t3["pilot"]) == set(PILOTS) and set(t3["assistant"]) == {"pd", "pd_firm", "same_as_solo"}
    assert (t3["n"] == N_TRIALS).all()


def test_differences_and_paired_t_tests_match_the_trials(trials, t3):
    for r in t3.itertuples():
        a, s = _cell(trials, r.pilot, r.assistant)[r.metric], _cell(trials, r.pilot, "none")[r.metric]
        if r.metric in metrics.COUNT_METRICS:
            assert r.assisted == a.sum() and r.solo == s.sum() and r.diff == a.sum() - s.sum()
        else:
            assert r.diff == pytest.approx(a.mean() - s.mean(), abs=1e-12)
        assert r.mean_trial_diff == pytest.approx((a - s).mean(), abs=1e-12)
        if r.assistant == "same_as_solo":
            assert math.isnan(r.t_p) and math.isnan(r.t_p_holm)
        else:
            assert r.t_p == pytest.approx(stats.ttest_rel(a, s).pvalue, rel=1e-10)
    assert (t3["t_p"].notna()).sum() == len(PILOTS) * 2 * len(report.TABLE_METRICS)


def test_holm_is_per_metric_across_every_cell(t3):
    for metric, g in t3.groupby("metric"):
        expected = _holm_by_hand(g["t_p"].tolist())
        np.testing.assert_allclose(g["t_p_holm"].to_numpy(float), expected, rtol=1e-12)
        finite = g["t_p"].notna()
        assert finite.sum() == 4                                  # m = 4 cells, not 6 rows
        assert (g.loc[finite, "t_p_holm"] >= g.loc[finite, "t_p"]).all()
    # the data hold both cases: cells significant after the correction, and cells only before it
    assert (t3["t_p_holm"] < 0.05).any()
    assert ((t3["t_p"] < 0.05) & (t3["t_p_holm"] >= 0.05)).any()


def test_wide_table_marks_exactly_the_holm_significant_cells(t3):
    wide = report.table3_wide(t3, 0.05)
    assert list(wide.columns.get_level_values(0).unique()) == report.TABLE_METRICS
    assert set(wide.columns.get_level_values(1)) == set(PILOTS)
    for r in t3.itertuples():
        text = wide.loc[r.assistant, (r.metric, r.pilot)]
        star = bool(r.t_p_holm < 0.05)
        assert text.endswith("*") == star
        number = f"{r.diff:.0f}" if r.metric == "crashes" else f"{r.diff:.1f}"
        assert text == number + ("*" if star else "")
    assert wide.stack(level=[0, 1], future_stack=True).str.endswith("*").sum() == (t3["t_p_holm"] < 0.05).sum()


def test_ranking_orders_assistants_by_mean_crash_difference_over_pilots(t3):
    rank = report.ranking(t3, 0.05)
    mean_diff = t3.pivot_table(index="assistant", columns="metric", values="diff", aggfunc="mean")
    expected = mean_diff.sort_values(["crashes", "pct_destab", "mean_abs_theta_deg"]).index.tolist()
    assert rank.index.tolist() == expected
    assert rank["rank"].tolist() == [1, 2, 3]
    assert rank.loc["same_as_solo", "crashes"] == 0
    assert rank["crashes"].is_monotonic_increasing
    for assistant in rank.index:
        assert rank.loc[assistant, "n_significant_holm"] == ((t3["assistant"] == assistant)
                                                             & (t3["t_p_holm"] < 0.05)).sum()
    assert rank.loc["same_as_solo", "n_significant_holm"] == 0


def test_cells_pair_only_with_their_own_pilots_solo_trials(trials):
    """An assisted cell whose baseline has no solo run is left out, not paired with another pilot."""
    orphan = trials[(trials["pilot"] == PILOTS[0]) & (trials["assistant"] == "pd")].assign(
        pilot="human_good", baseline_key="key-human_good")
    t3 = report.table3(pd.concat([trials, orphan], ignore_index=True))
    assert "human_good" not in set(t3["pilot"])
    part = trials[trials["trial"] < 5]                            # solo and assisted share 5 trials
    lopsided = pd.concat([part[part["assistant"] == "none"], trials[trials["assistant"] == "pd"]])
    assert (report.table3(lopsided)["n"] == 5).all()
