"""How far the store's digital-twins study agrees with the paper's: signs of Table 3, and the
paper's stated findings (§5.1 and Table 3's caption) re-tested one by one.

The paper's Table 3 ships as package data (`vip/data/paper/table3.csv`, source and transcription
notes beside it). Everything else comes from the report's per-trial frame and Table 3
(`vip.differences`), at the store's full number of trials per cell.

Sign rule: a cell agrees when the store's assisted − solo difference has the paper's sign. A
paper value of exactly 0 ("no change") agrees when the store's difference is 0 or not
Holm-significant (corrected p ≥ alpha, or no p); a store difference of 0 against a non-zero
paper value disagrees. Cells the store lacks are "not run" and count nowhere.

Verdicts: "holds", "does not hold", or "not run" when a cell or pilot the finding needs is not in
the store. A test "holds" only in the paper's direction and, where it has a p, at p < alpha.
"""
from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from typing import Callable, Mapping

import numpy as np
import pandas as pd
from scipy import stats

from vip import metrics
from vip.differences import PAIR_KEY, TABLE_METRICS, pooled, ranking, trials_per_cell

MARS_PILOTS = ["good_mars", "med_mars", "bad_mars"]
VIP_PILOTS = ["good_vip", "med_vip", "bad_vip"]
PILOTS = MARS_PILOTS + VIP_PILOTS
HOLDS, FAILS, NOT_RUN = "holds", "does not hold", "not run"
ALL = "all"


def paper_table3() -> pd.DataFrame:
    """The paper's Table 3, long: assistant, metric, pilot, value (assisted − solo, 3 trials)."""
    with resources.files("vip.data").joinpath("paper/table3.csv").open() as f:
        return pd.read_csv(f, dtype={"assistant": str, "metric": str, "pilot": str, "value": float})


# ---------------------------------------------------------------------------------------------
# Signs of Table 3

def sign_agreement(t3: pd.DataFrame, alpha: float, paper: pd.DataFrame | None = None) -> pd.DataFrame:
    """One row per paper cell: its value, the store's diff, t_p_holm and n (NaN when not run)
    and `match` (True / False; NA when not run), by the module's sign rule."""
    paper = paper_table3() if paper is None else paper
    ours = t3[["assistant", "metric", "pilot", "diff", "t_p_holm", "n"]] if len(t3) else \
        pd.DataFrame(columns=["assistant", "metric", "pilot", "diff", "t_p_holm", "n"])
    cells = paper.rename(columns={"value": "paper"}).merge(ours, on=["assistant", "metric", "pilot"], how="left")
    run = cells["diff"].notna()
    significant = cells["t_p_holm"] < alpha  # NaN p: not significant
    same_sign = np.sign(cells["diff"]) == np.sign(cells["paper"])
    match = np.where(cells["paper"] == 0, (cells["diff"] == 0) | ~significant, same_sign)
    cells["match"] = pd.array(np.where(run, match, pd.NA), dtype="boolean")
    return cells


def agreement_shares(cells: pd.DataFrame) -> pd.DataFrame:
    """Per metric × assistant, per metric, per assistant and overall (`all`): n_cells (run),
    n_match and share = n_match / n_cells (NaN when none ran)."""
    rows = []
    for keys in (["metric", "assistant"], ["metric"], ["assistant"], []):
        for key, part in (cells.groupby(keys, sort=False) if keys else [((), cells)]):
            row = {"metric": ALL, "assistant": ALL, **dict(zip(keys, key if isinstance(key, tuple) else (key,)))}
            done = part["match"].dropna()
            rows.append({**row, "n_cells": len(done), "n_match": int(done.sum())})
    out = pd.DataFrame(rows)
    out["share"] = out["n_match"] / out["n_cells"].replace(0, np.nan)
    return out


# ---------------------------------------------------------------------------------------------
# Findings

@dataclass(frozen=True)
class Evidence:
    """What the findings are tested on: the per-trial frame and Table 3 of the store (full n),
    each assistant's family (e.g. "rl", "dl"), the significance level and the relative
    difference up to which two pilots' solo values count as alike."""

    trials: pd.DataFrame
    t3: pd.DataFrame
    families: Mapping[str, str]
    alpha: float
    alike_within: float

    def cells(self, assistant: str, metric: str, pilots: list[str] = PILOTS) -> pd.DataFrame:
        t = self.t3
        return t[(t["assistant"] == assistant) & (t["metric"] == metric) & t["pilot"].isin(pilots)].set_index("pilot")

    def missing(self, assistants: list[str], pilots: list[str] = PILOTS) -> list[str]:
        """`assistant/pilot` cells (`none/pilot` = solo) the store lacks."""
        have = set(zip(self.trials["assistant"], self.trials["pilot"]))
        return [f"{a}/{p}" for a in assistants for p in pilots if (a, p) not in have]

    def trials_per_cell(self) -> str:
        return trials_per_cell(self.t3)

    def solo(self, pilot: str) -> pd.DataFrame:
        return self.trials[(self.trials["assistant"] == "none") & (self.trials["pilot"] == pilot)]


def _result(test: str, statistic: str, verdict: str, p: float = np.nan, n: int = 0, n_of: str = "") -> dict:
    return {"test": test, "statistic": statistic, "p": p, "n": n, "n_of": n_of, "verdict": verdict}


def _not_run(test: str, missing: list[str]) -> dict:
    shown = ", ".join(missing[:6]) + (f" and {len(missing) - 6} more" if len(missing) > 6 else "")
    return _result(test, f"not in the store: {shown}", NOT_RUN)


def _pilots_label(pilots: list[str]) -> str:
    return {tuple(PILOTS): "the 6 twins", tuple(MARS_PILOTS): "the 3 MARS twins",
            tuple(VIP_PILOTS): "the 3 VIP twins"}.get(tuple(pilots), ", ".join(pilots))


def _significant_reduction(st: pd.Series, alpha: float) -> bool:
    return bool(st["mean_diff"] < 0 and st["t_p"] < alpha)


def reduces(ev: Evidence, assistant: str, metric: str, pilots: list[str] = PILOTS) -> dict:
    """A significant reduction of `metric`, all trials of the pilots pooled."""
    test = (f"paired two-tailed t-test of assisted − solo {metric} per trial, trials of "
            f"{_pilots_label(pilots)} pooled; holds if mean < 0 and p < {ev.alpha:g}")
    miss = ev.missing([assistant, "none"], pilots)
    if miss:
        return _not_run(test, miss)
    st = pooled(ev.trials, assistant, pilots).loc[metric]
    statistic = (f"mean Δ {st['mean_diff']:+.3g} per trial (95 % CI {st['ci_low']:+.3g} to {st['ci_high']:+.3g}), "
                 f"d_z {st['cohens_dz']:+.2f}")
    return _result(test, statistic, HOLDS if _significant_reduction(st, ev.alpha) else FAILS, st["t_p"], int(st["n"]),
                   f"trial pairs ({len(pilots)} pilots × {ev.trials_per_cell()})")


def transfers(ev: Evidence, assistant: str, metrics_: tuple[str, ...]) -> dict:
    """Significant reductions within the MARS twins and, separately, within the VIP twins."""
    test = (f"paired two-tailed t-tests of {' and '.join(metrics_)}, trials of the 3 MARS twins pooled and of "
            f"the 3 VIP twins pooled ({2 * len(metrics_)} tests); holds if every mean < 0 with p < {ev.alpha:g}")
    miss = ev.missing([assistant, "none"], PILOTS)
    if miss:
        return _not_run(test, miss)
    parts, ok, ps, n = [], True, [], 0
    for task, pilots in (("MARS", MARS_PILOTS), ("VIP", VIP_PILOTS)):
        table = pooled(ev.trials, assistant, pilots)
        for m in metrics_:
            st = table.loc[m]
            ok &= _significant_reduction(st, ev.alpha)
            ps.append(st["t_p"])
            parts.append(f"{task} {m} {st['mean_diff']:+.3g} (p {st['t_p']:.2g})")
        n += int(table.loc[metrics_[0], "n"])
    return _result(test, "mean Δ per trial: " + "; ".join(parts), HOLDS if ok else FAILS, float(np.max(ps)), n,
                   f"trial pairs (6 pilots × {ev.trials_per_cell()}); p = the largest")


def reduces_for_every_pilot(ev: Evidence, assistant: str, metric: str) -> dict:
    """Table 3's cell of every twin below 0 (signs, as the paper's table shows)."""
    test = f"sign of Table 3's {metric} cell (assisted − solo) for each of the 6 twins; holds if all < 0"
    miss = ev.missing([assistant, "none"], PILOTS)
    if miss:
        return _not_run(test, miss)
    c = ev.cells(assistant, metric).reindex(PILOTS)
    below = int((c["diff"] < 0).sum())
    sig = int(((c["diff"] < 0) & (c["t_p_holm"] < ev.alpha)).sum())
    values = ", ".join(f"{p} {v:+g}" for p, v in c["diff"].items())
    statistic = f"{below} of 6 below 0, {sig} of them Holm p < {ev.alpha:g} ({values})"
    return _result(test, statistic, HOLDS if below == len(PILOTS) else FAILS, n=len(PILOTS),
                   n_of=f"cells of {ev.trials_per_cell()} trials")


def strongest(ev: Evidence, assistant: str) -> dict:
    """First in the report's ranking (mean crash difference over the twins, ties by % destab.)."""
    test = "the report's ranking over the 6 twins (mean Δ crashes per cell, then % destab., then μ|θ|); holds if first"
    miss = ev.missing([assistant, "none"], PILOTS)
    if miss:
        return _not_run(test, miss)
    rank = ranking(ev.t3[ev.t3["pilot"].isin(PILOTS)], ev.alpha)
    r = int(rank.loc[assistant, "rank"])
    best = rank.index[0]
    statistic = (f"rank {r} of {len(rank)}; mean Δ crashes per cell {rank.loc[assistant, 'crashes']:+.3g}"
                 + ("" if best == assistant else f" (first: {best} {rank.loc[best, 'crashes']:+.3g})"))
    return _result(test, statistic, HOLDS if r == 1 else FAILS, n=len(rank),
                   n_of=f"assistants ranked, cells of {ev.trials_per_cell()} trials")


def family_better(ev: Evidence, better: str, worse: str, metric: str) -> dict:
    """One family's assistants ahead of another's on average: per (twin, trial) the mean of the
    family's assisted values, the two families paired by trial (the solo trial cancels)."""
    test = (f"paired two-tailed t-test over (twin, trial) of the mean assisted {metric} of the {better} assistants "
            f"minus that of the {worse} ones; holds if mean < 0 and p < {ev.alpha:g}")
    t = ev.trials[ev.trials["pilot"].isin(PILOTS) & (ev.trials["assistant"] != "none")]
    fam = t["assistant"].map(lambda a: ev.families.get(a, ""))
    members = {f: sorted(t.loc[fam == f, "assistant"].unique()) for f in (better, worse)}
    if not members[better] or not members[worse]:
        return _not_run(test, [f"{f} assistants" for f in (better, worse) if not members[f]])
    means = {f: t[fam == f].groupby(PAIR_KEY)[[metric]].mean() for f in (better, worse)}
    common = means[better].index.intersection(means[worse].index)
    st = metrics.paired_differences(means[better].loc[common], means[worse].loc[common]).loc[metric]
    cell = {f: ev.t3[(ev.t3["metric"] == metric) & ev.t3["assistant"].isin(members[f])
                     & ev.t3["pilot"].isin(PILOTS)]["diff"].mean() for f in (better, worse)}
    statistic = (f"mean Δ {metric} per cell: {better} {cell[better]:+.3g} ({len(members[better])} assistants), "
                 f"{worse} {cell[worse]:+.3g} ({len(members[worse])}); {better} − {worse} "
                 f"{st['mean_diff']:+.3g} per trial")
    return _result(test, statistic, HOLDS if _significant_reduction(st, ev.alpha) else FAILS, st["t_p"],
                   int(st["n"]), f"(twin, trial) pairs, {ev.trials_per_cell()} trials per cell")


def as_much_as_only_for(ev: Evidence, assistant: str, other: str, pilot: str, metric: str) -> dict:
    """`assistant` reduces `metric` at least as much as `other` for `pilot`, and less for every
    other twin."""
    test = (f"signs of Table 3's {metric} cells: {assistant} < 0 and ≤ {other} for {pilot}, "
            f"{assistant} > {other} for the 5 other twins; holds if all")
    miss = ev.missing([assistant, other, "none"], PILOTS)
    if miss:
        return _not_run(test, miss)
    a, o = ev.cells(assistant, metric)["diff"], ev.cells(other, metric)["diff"]
    there = bool(a[pilot] < 0 and a[pilot] <= o[pilot])
    less = [p for p in PILOTS if p != pilot and a[p] > o[p]]
    statistic = (f"{pilot}: {a[pilot]:+g} vs {o[pilot]:+g}; reduces less than {other} for {len(less)} of "
                 f"{len(PILOTS) - 1} other twins")
    return _result(test, statistic, HOLDS if there and len(less) == len(PILOTS) - 1 else FAILS,
                   n=2 * len(PILOTS), n_of=f"cells of {ev.trials_per_cell()} trials")


def _solo_means(ev: Evidence, *pilots: str) -> dict[str, pd.Series]:
    return {p: ev.solo(p)[TABLE_METRICS].mean() for p in pilots}


def solo_worse(ev: Evidence, pilot: str, than: str) -> dict:
    """A twin's solo flights worse (higher) than another's on most of Table 1's metrics."""
    half = len(TABLE_METRICS) // 2
    test = (f"Welch two-tailed t-test per Table-1 metric of the solo trials of {pilot} vs {than}; holds if "
            f"higher with p < {ev.alpha:g} on more than {half} of {len(TABLE_METRICS)} metrics")
    miss = ev.missing(["none"], [pilot, than])
    if miss:
        return _not_run(test, miss)
    x, y = ev.solo(pilot), ev.solo(than)
    worse, parts = 0, []
    for m in TABLE_METRICS:
        p = float(stats.ttest_ind(x[m], y[m], equal_var=False).pvalue)
        worse += bool(x[m].mean() > y[m].mean() and p < ev.alpha)
        parts.append(f"{m} {x[m].mean():.3g} vs {y[m].mean():.3g} (p {p:.2g})")
    return _result(test, f"worse on {worse} of {len(TABLE_METRICS)}, means per trial: " + "; ".join(parts),
                   HOLDS if worse > half else FAILS, n=len(x) + len(y), n_of="solo trials (both twins)")


def solo_nearer(ev: Evidence, pilot: str, nearer: str, farther: str) -> dict:
    """A twin's solo means nearer one twin's than another's on most of Table 1's metrics."""
    half = len(TABLE_METRICS) // 2
    test = (f"solo means per trial per Table-1 metric: |{pilot} − {nearer}| < |{pilot} − {farther}|; holds if on "
            f"more than {half} of {len(TABLE_METRICS)} metrics")
    miss = ev.missing(["none"], [pilot, nearer, farther])
    if miss:
        return _not_run(test, miss)
    m = _solo_means(ev, pilot, nearer, farther)
    closer = [k for k in TABLE_METRICS if abs(m[pilot][k] - m[nearer][k]) < abs(m[pilot][k] - m[farther][k])]
    parts = [f"{k} {m[pilot][k]:.3g} vs {m[nearer][k]:.3g} / {m[farther][k]:.3g}" for k in TABLE_METRICS]
    return _result(test, f"nearer {nearer} on {len(closer)} of {len(TABLE_METRICS)} ({pilot} vs {nearer} / "
                   f"{farther}): " + "; ".join(parts), HOLDS if len(closer) > half else FAILS,
                   n=len(ev.solo(pilot)), n_of=f"solo trials of {pilot}")


def solo_alike(ev: Evidence, pilot: str, other: str) -> dict:
    """Two twins' solo means within a relative band of each other on most of Table 1's metrics."""
    half = len(TABLE_METRICS) // 2
    test = (f"solo means per trial per Table-1 metric: |{pilot} − {other}| ≤ {ev.alike_within:.0%} of {other}; "
            f"holds if on more than {half} of {len(TABLE_METRICS)} metrics")
    miss = ev.missing(["none"], [pilot, other])
    if miss:
        return _not_run(test, miss)
    m = _solo_means(ev, pilot, other)
    rel = {k: abs(m[pilot][k] - m[other][k]) / abs(m[other][k]) if m[other][k] else np.inf for k in TABLE_METRICS}
    within = sum(v <= ev.alike_within for v in rel.values())
    parts = [f"{k} {m[pilot][k]:.3g} vs {m[other][k]:.3g} ({rel[k]:.0%})" for k in TABLE_METRICS]
    return _result(test, f"alike on {within} of {len(TABLE_METRICS)}, means per trial: " + "; ".join(parts),
                   HOLDS if within > half else FAILS, n=len(ev.solo(pilot)) + len(ev.solo(other)),
                   n_of="solo trials (both twins)")


def each_reduces_somewhere(ev: Evidence, assistants: list[str]) -> dict:
    """Every assistant has at least one Holm-significant negative Table-3 cell among the twins."""
    test = (f"Table 3's cells over the 6 twins and 6 metrics; holds if each assistant has a cell < 0 with Holm "
            f"p < {ev.alpha:g}")
    miss = ev.missing(assistants + ["none"], PILOTS)
    if miss:
        return _not_run(test, miss)
    t = ev.t3[ev.t3["pilot"].isin(PILOTS)]
    sig = t[(t["diff"] < 0) & (t["t_p_holm"] < ev.alpha)].groupby("assistant").size().reindex(assistants).fillna(0)
    statistic = "significant reductions: " + ", ".join(f"{a} {int(k)}" for a, k in sig.items())
    return _result(test, statistic, HOLDS if (sig > 0).all() else FAILS,
                   n=len(assistants) * len(PILOTS) * len(TABLE_METRICS), n_of=f"cells of {ev.trials_per_cell()} trials")


@dataclass(frozen=True)
class Finding:
    key: str
    statement: str
    source: str
    paper_p: str
    check: Callable[..., dict]
    args: tuple = ()


PAPER_ASSISTANTS = ["sac", "sac_airl", "ddpg", "mlp_gmb_0", "lstm_g_0.2"]
FINDINGS = [
    Finding("sac_airl_strongest", "SAC-AIRL is the overall strongest assistant for digital twins", "§5.1", "",
            strongest, ("sac_airl",)),
    Finding("sac_airl_crashes", "SAC-AIRL decreases crashes significantly", "§5.1", "< 0.0001",
            reduces, ("sac_airl", "crashes")),
    Finding("sac_airl_pct_destab", "SAC-AIRL decreases % destabilizing deflections significantly", "§5.1", "< 0.0001",
            reduces, ("sac_airl", "pct_destab")),
    Finding("sac_airl_rms_omega", "SAC-AIRL decreases RMS velocity significantly", "§5.1", "< 0.0001",
            reduces, ("sac_airl", "rms_omega_deg_s")),
    Finding("rl_beats_dl", "RL models are generally better assistants than DL models over human data (crashes)",
            "§5.1", "", family_better, ("rl", "dl", "crashes")),
    Finding("mlp_gmb_0_like_sac_airl_good_mars",
            "MLP-GMB-0 decreased crashes as much as SAC-AIRL, but for the Good MARS twin only", "§5.1", "",
            as_much_as_only_for, ("mlp_gmb_0", "sac_airl", "good_mars", "crashes")),
    Finding("med_vip_worse", "The Medium exemplar performs significantly worse trained over VIP data than over MARS "
            "data (solo)", "§5.1", "", solo_worse, ("med_vip", "med_mars")),
    Finding("bad_vip_like_med_mars", "The Bad VIP twin performs much more like the Medium MARS twin (than the Bad "
            "MARS twin; solo)", "§5.1", "", solo_nearer, ("bad_vip", "med_mars", "bad_mars")),
    Finding("good_alike", "Good pilot models are roughly consistent with each other across tasks (solo)", "§5.1", "",
            solo_alike, ("good_vip", "good_mars")),
    Finding("sac_airl_every_pilot", "SAC-AIRL reduces crashes in both tasks for all proficiency levels", "§5.1", "",
            reduces_for_every_pilot, ("sac_airl", "crashes")),
    Finding("ddpg_crashes", "DDPG reduces crashes", "§5.1", "0.0002", reduces, ("ddpg", "crashes")),
    Finding("mlp_gmb_0_crashes", "MLP-GMB-0 reduces crashes", "§5.1", "0.0033", reduces, ("mlp_gmb_0", "crashes")),
    Finding("ddpg_pct_destab", "DDPG reduces destabilizing deflections", "§5.1", "0.0006",
            reduces, ("ddpg", "pct_destab")),
    Finding("mlp_gmb_0_pct_destab", "MLP-GMB-0 reduces destabilizing deflections", "§5.1", "0.0080",
            reduces, ("mlp_gmb_0", "pct_destab")),
    Finding("ddpg_transfer", "DDPG's reductions hold for twins trained over both MARS and VIP data (transfer)",
            "§5.1", "", transfers, ("ddpg", ("crashes", "pct_destab"))),
    Finding("mlp_gmb_0_transfer", "MLP-GMB-0's reductions hold for twins trained over both MARS and VIP data "
            "(transfer)", "§5.1", "", transfers, ("mlp_gmb_0", ("crashes", "pct_destab"))),
    Finding("shown_reduce_somewhere", "The assistants shown achieved a significant reduction in at least one metric",
            "Table 3 caption", "", each_reduces_somewhere, (PAPER_ASSISTANTS,)),
]


def findings(ev: Evidence, which: list[Finding] = FINDINGS) -> pd.DataFrame:
    """One row per finding: statement, source, test, statistic, p, the paper's p, n, what n
    counts and the verdict; indexed by the finding's key."""
    rows = []
    for f in which:
        rows.append({"finding": f.key, "statement": f.statement, "source": f.source,
                     **f.check(ev, *f.args), "paper_p": f.paper_p})
    return pd.DataFrame(rows).set_index("finding")[
        ["statement", "source", "test", "statistic", "p", "paper_p", "n", "n_of", "verdict"]]
