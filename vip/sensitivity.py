"""How the digital-twins answer depends on the pilot-response rule (experiment=digital_twins_sensitivity).

Input: the per-trial metrics of cell runs (`vip.report.per_trial_table`) with each run's trial
parameters (`follow`, `reaction_delay_s`, `ref_frame_rate_hz`, `acceptance_prob`). A *rule* is one
combination of them (`rule_label`); within a rule every assisted trial pairs with the solo trial of
the same pilot and index (common random numbers), so a rule's crash difference is a paired
difference over pilots × trials.

The x-axis of the figure is the suggestion's delay in *pendulum* time: τ for the physics-time
rules (lagged, onset), τ·rate·dt for ref (REF's wall-clock τ over a frame clock of `rate` frames
per second, one dt = 5-ms step per frame). Acceptance variants are drawn against their
acceptance probability in a panel of their own.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from vip import figures, metrics
from vip import paper_agreement as pa
from vip.differences import table3
from vip.sim.coperf import TrialParams
from vip.sim.trigger import FOLLOW
from vip.tables import markdown

RULE_COLUMNS = ("follow", "reaction_delay_s", "ref_frame_rate_hz", "acceptance_prob")
DEFAULT_ACCEPTANCE = TrialParams().acceptance_prob  # the grid's; a rule label names only another one
PARAM_KEYS = {c: f"trial.{c}" for c in RULE_COLUMNS}  # MLflow params of a cell run


def rule_label(follow: str, reaction_delay_s: float, ref_frame_rate_hz: float, acceptance_prob: float) -> str:
    """A short, unique name of a pilot-response rule, e.g. 'lagged τ=0.4 s', 'ref 60 fps, p=0.5'."""
    if float(reaction_delay_s) == 0.0 and follow in ("lagged", "onset"):
        base = "immediate (τ=0)"
    elif follow == "ref":
        base = f"ref {float(ref_frame_rate_hz):g} fps"
    else:
        base = f"{follow} τ={float(reaction_delay_s):g} s"
    return base if float(acceptance_prob) == DEFAULT_ACCEPTANCE else f"{base}, p={float(acceptance_prob):g}"


def pendulum_delay_s(follow: str, reaction_delay_s: float, ref_frame_rate_hz: float, dt_s: float = 0.005) -> float:
    """The suggestion's delay in pendulum time (s): τ, or for ref τ·rate frames of dt each."""
    if follow == "ref":
        return float(reaction_delay_s) * float(ref_frame_rate_hz) * dt_s
    return float(reaction_delay_s)


def with_rules(trials: pd.DataFrame) -> pd.DataFrame:
    """`trials` plus `rule` and `pendulum_delay_s` columns from its rule columns."""
    t = trials.copy()
    keys = [tuple(r) for r in t[list(RULE_COLUMNS)].itertuples(index=False)]
    t["rule"] = [rule_label(*k) for k in keys]
    t["pendulum_delay_s"] = [pendulum_delay_s(*k[:3]) for k in keys]
    return t


def in_rule_order(trials: pd.DataFrame) -> pd.DataFrame:
    """`trials` (with `with_rules`' columns) ordered by rule, as the experiment lists them — τ = 0,
    lagged, onset by delay, ref by falling frame rate, then the varied acceptances — each rule's
    rows in their own order: the tables' rows and columns then do not depend on which of a
    sweep's jobs finished first."""
    family = trials["follow"].map({f: i + 1 for i, f in enumerate(FOLLOW)})  # 0: τ = 0, lagged or onset
    key = pd.DataFrame({
        "family": family.where(~trials["rule"].str.startswith("immediate"), 0),
        "delay": trials["reaction_delay_s"].astype(float),
        "fps": -trials["ref_frame_rate_hz"].astype(float),
        "p": trials["acceptance_prob"].astype(float),
    }, index=trials.index)
    key["varied"] = key["p"] != DEFAULT_ACCEPTANCE
    return trials.loc[key.sort_values(["varied", "family", "delay", "fps", "p"], kind="stable").index]


def crash_differences(trials: pd.DataFrame, metric: str = "crashes") -> pd.DataFrame:
    """Per rule × assistant: mean paired (assisted − solo) `metric` per trial over all pilots' trials,
    its 95 % t confidence interval, the bootstrap CI, the paired t-test p, and n (pairs).

    Pairs are (pilot, trial index) within the rule; a rule without solo cells gives no rows."""
    t = trials if "rule" in trials.columns else with_rules(trials)
    rows = []
    for rule, g in t.groupby("rule", sort=False):
        key = ["pilot", "trial"]
        solo = g[g["assistant"] == "none"].set_index(key)
        for assistant, a in g[g["assistant"] != "none"].groupby("assistant", sort=False):
            a = a.set_index(key)
            common = a.index.intersection(solo.index)
            if common.empty:
                continue
            diff = a.loc[common, metric].to_numpy(float) - solo.loc[common, metric].to_numpy(float)
            st = metrics.paired_differences(a.loc[common, [metric]].reset_index(drop=True),
                                            solo.loc[common, [metric]].reset_index(drop=True)).loc[metric]
            n = diff.size
            half = _t_half_width(diff)
            first = a.iloc[0]
            rows.append({"rule": rule, "follow": first["follow"], "pendulum_delay_s": first["pendulum_delay_s"],
                         "acceptance_prob": first["acceptance_prob"], "assistant": assistant, "metric": metric,
                         "mean_diff": float(diff.mean()), "ci95_low": float(diff.mean() - half),
                         "ci95_high": float(diff.mean() + half), "boot_low": st["ci_low"], "boot_high": st["ci_high"],
                         "t_p": st["t_p"], "n": n, "n_pilots": a.loc[common].index.get_level_values(0).nunique()})
    return pd.DataFrame(rows)


def _t_half_width(diff: np.ndarray, level: float = 0.95) -> float:
    """Half-width of the t confidence interval of the mean (NaN for n < 2)."""
    from scipy import stats

    n = diff.size
    if n < 2:
        return float("nan")
    sd = diff.std(ddof=1)
    return float(stats.t.ppf(0.5 + level / 2, n - 1) * sd / math.sqrt(n))


def panels(diffs: pd.DataFrame) -> dict[str, pd.DataFrame]:
    """The figure's panels: lagged, onset (both with the τ = 0 rule), ref, and acceptance."""
    d = diffs
    default_p = d["acceptance_prob"] == DEFAULT_ACCEPTANCE
    immediate = d["rule"].str.startswith("immediate") & default_p
    varied = d.loc[~default_p, "rule"].str.split(",").str[0]  # the rule whose acceptance was varied
    out = {
        "lagged (physics time)": d[((d["follow"] == "lagged") & default_p) | immediate],
        "onset (physics time)": d[((d["follow"] == "onset") & default_p) | immediate],
        "ref (REF's frame clock)": d[(d["follow"] == "ref") & default_p],
        "acceptance (default rule)": d[~default_p | d["rule"].isin(set(varied))],
    }
    return {k: v for k, v in out.items() if not v.empty}


def figure(diffs: pd.DataFrame, path: Path) -> Path | None:
    """Crash difference (assisted − solo per trial, 95 % CI) against the delay in pendulum time,
    one line per assistant, one panel per rule family; acceptance against p."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = panels(diffs)
    if not groups:
        return None

    assistants = sorted(diffs["assistant"].unique())
    styles = dict(zip(assistants, figures.series_styles(len(assistants))))
    fig, axes = plt.subplots(1, len(groups), figsize=(4.2 * len(groups), 3.8), sharey=True, squeeze=False)
    for ax, (title, g) in zip(axes[0], groups.items()):
        x_col = "acceptance_prob" if title.startswith("acceptance") else "pendulum_delay_s"
        for a in assistants:
            s = g[g["assistant"] == a].sort_values(x_col)
            if s.empty:
                continue
            x = s[x_col].to_numpy(float)
            ax.errorbar(x, s["mean_diff"], yerr=[s["mean_diff"] - s["ci95_low"], s["ci95_high"] - s["mean_diff"]],
                        ms=3, capsize=2, lw=1.2, label=a, **styles[a])
        ax.axhline(0.0, color="0.4", lw=0.8, ls="--")
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("acceptance probability (0…1)" if x_col == "acceptance_prob"
                      else "suggestion delay in pendulum time (s)")
    n = int(diffs["n"].max())
    axes[0][0].set_ylabel(f"crashes per trial, assisted − solo (count;\nmean, 95 % CI, n = {n} paired trials)")
    axes[0][-1].legend(fontsize=7, loc="best")
    fig.tight_layout()
    return figures.save(fig, path)


def findings_by_rule(trials: pd.DataFrame, families: dict[str, str], alpha: float, alike_within: float) -> pd.DataFrame:
    """The paper's findings (vip.paper_agreement) re-tested under each rule: one row per finding,
    one column per rule, each entry the verdict (holds / does not hold / not run)."""
    t = trials if "rule" in trials.columns else with_rules(trials)
    cols, signs = {}, {}
    for rule, g in t.groupby("rule", sort=False):
        t3 = table3(g)  # once per rule: the findings and the crash signs both read it
        cols[rule] = pa.findings(pa.Evidence(g, t3, families, alpha, alike_within))["verdict"]
        signs[rule] = _crash_signs(t3, alpha)
    out = pd.DataFrame(cols)
    out.loc["table3_crash_signs"] = signs
    statements = pa.findings(pa.Evidence(t.iloc[:0], table3(t.iloc[:0]), families, alpha, alike_within))["statement"]
    statements["table3_crash_signs"] = "Crash cells of the paper's Table 3 whose sign the store reproduces"
    out.insert(0, "statement", statements.reindex(out.index))
    return out


def _crash_signs(t3: pd.DataFrame, alpha: float) -> str:
    """'k/n' crash cells of the paper's Table 3 (`t3`: a rule's vip.differences.table3) with the
    paper's sign (vip.paper_agreement's rule)."""
    cells = pa.sign_agreement(t3, alpha)
    done = cells[cells["metric"] == "crashes"]["match"].dropna()
    return f"{int(done.sum())}/{len(done)}"


def write(trials: pd.DataFrame, families: dict[str, str], alpha: float, alike_within: float, out: Path) -> dict:
    """sensitivity_crashes.csv/.md (crash difference per rule × assistant), sensitivity_findings.csv/.md
    (which findings hold under which rule) and sensitivity_crashes.png."""
    out.mkdir(parents=True, exist_ok=True)
    t = in_rule_order(with_rules(trials))
    diffs = crash_differences(t)
    diffs.to_csv(out / "sensitivity_crashes.csv", index=False)
    n = int(diffs["n"].max()) if len(diffs) else 0
    wide = diffs.assign(text=diffs.apply(
        lambda r: f"{r['mean_diff']:+.2f} [{r['ci95_low']:+.2f}, {r['ci95_high']:+.2f}]", axis=1)
    ).pivot(index="assistant", columns="rule", values="text").reindex(columns=list(dict.fromkeys(diffs["rule"])))
    found = findings_by_rule(t, families, alpha, alike_within)
    found.to_csv(out / "sensitivity_findings.csv")
    (out / "sensitivity.md").write_text(
        "# Sensitivity of the answer to the pilot-response rule\n\n"
        f"Crashes per trial, assisted − solo (mean and 95 % t CI over n = {n} paired trials: 6 twins × "
        f"{n // 6 if n else 0} trials; negative = fewer crashes):\n\n{markdown(wide, index=True)}\n\n"
        f"The paper's findings under each rule (α = {alpha:g}; tests as in paper_agreement.md, over the "
        f"assistants of this experiment):\n\n{markdown(found, index=True)}\n")
    written = {"sensitivity": out / "sensitivity.md", "sensitivity_crashes": out / "sensitivity_crashes.csv",
               "sensitivity_findings": out / "sensitivity_findings.csv"}
    png = figure(diffs, out / "sensitivity_crashes.png")
    if png:
        written["sensitivity_figure"] = png
    return written
