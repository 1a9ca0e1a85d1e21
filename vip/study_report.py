"""Analysis of the human-subject study (paper §5.2) from its trial files: `human_ai_report(root, out)`.

Reads `<root>/<participant>/session<k>/<task>/trial_<i>.*` (`vip.play.store`) and writes Markdown,
CSV tables and a figure to `out`:

* `task_metrics.csv` — per participant and task, the per-step metrics of `vip.metrics` over the
  task's non-catch trials (crashes and recoveries summed, everything else averaged: the paper's
  convention), plus the paper's score Eq. 2 (`vip.metrics.score`, max_R and max_C over all
  participant-task rows of the study).
* `wilcoxon.csv` — Wilcoxon signed-rank tests of the score, paired by participant: session-1
  solo vs session-2 solo (the "no learning" baseline) and session-2 solo vs session-2 assisted by
  the original model (the paper: p = .2627 and .3681).
* `follow.csv` — suggestion following with the 450-ms window actually applied (REF's test was
  reversed and never applied): a *cue episode* is a maximal run of steps with the same arrow on
  screen; it is *followed* if the person's input has the arrow's sign at some step within
  `follow_window_s` of the episode's onset. Also REF's row measure with the window applied
  (steps in the first 450 ms of an episode whose input has the arrow's sign, over all steps).
  Catch trials (random arrows) are reported separately.
* `disagreements.csv` — coaching disagreements per assistant (the paper's Table 4): per
  participant the mean number of stored disagreement samples (model updates) and of disagreeing
  physics steps per coaching trial, then mean and SD over the participants who coached it.
* `survey.csv` — mean impact and trust per assistant and version; preferred counts.
* `differences.csv` / `differences.png` — assisted minus solo of the same session, per task and
  assistant (the paper's Fig. 5; negative = fewer / lower).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from vip import figures, metrics
from vip.play import store
from vip.tables import markdown

FOLLOW_WINDOW_S = 0.45
DIFF_METRICS = ("crashes", "pct_destab", "mean_abs_theta_deg", "sd_theta_deg", "mean_abs_omega_deg_s",
                "rms_omega_deg_s", "mean_abs_d")
DIFF_TICKS = ("crashes (count)", "% destab. (pp)", "μ|θ| (°)", "σ(θ) (°)", "μ|ω| (°/s)", "RMS ω (°/s)", "μ|d| (0…1)")


# ---------------------------------------------------------------------------------------------
# Loading

def task_folders(root: Path):
    """(participant, session, task, folder) of every task folder with finished trials."""
    for pdir in sorted(p for p in Path(root).iterdir() if p.is_dir() and (p / "participant.json").exists()):
        for sdir in sorted(pdir.glob("session*")):
            session = int(sdir.name[len("session"):])
            for tdir in sorted(d for d in sdir.iterdir() if d.is_dir()):
                if any(tdir.glob("trial_*.json")):
                    yield pdir.name, session, tdir.name, tdir


def load_tasks(root: Path) -> dict:
    out = {}
    for participant, session, task, folder in task_folders(root):
        frame, metas = store.load_task(folder)
        out[(participant, session, task)] = (frame, metas)
    return out


# ---------------------------------------------------------------------------------------------
# Measures

def follow_stats(frame: pd.DataFrame, dt_s: float, window_s: float = FOLLOW_WINDOW_S) -> dict:
    """Cue episodes and how many were followed within window_s of their onset (module docstring)."""
    episodes = followed = rows_followed = 0
    rows = 0
    w = int(round(window_s / dt_s))
    for _, f in frame.groupby("trial", sort=True):
        arrow = f["arrow"].to_numpy().astype(int)
        sign_in = np.sign(f["pilot_action"].to_numpy(float))
        rows += len(arrow)
        onset = np.flatnonzero((arrow != 0) & (np.r_[0, arrow[:-1]] != arrow))
        ends = np.r_[np.flatnonzero(np.diff(arrow) != 0) + 1, len(arrow)]
        for s in onset:
            e = ends[ends > s][0]
            stop = min(e, s + w + 1)
            hit = sign_in[s:stop] == arrow[s]
            episodes += 1
            followed += bool(hit.any())
            rows_followed += int(hit.sum())
    return {"episodes": episodes, "followed": followed,
            "follow_rate": followed / episodes if episodes else float("nan"),
            "rows_followed_in_window": rows_followed, "rows": rows,
            "prop_rows_followed": rows_followed / rows if rows else float("nan")}


def task_table(tasks: dict) -> pd.DataFrame:
    """Per participant × task metrics over non-catch trials, with the assistant that was there."""
    rows = []
    for (participant, session, task), (frame, metas) in tasks.items():
        catch = {m["trial_index"] for m in metas if m.get("catch")}
        f = frame[~frame["trial"].isin(catch)]
        if not len(f):
            continue
        agg = metrics.aggregate(metrics.per_trial(f))
        m0 = metas[0]
        rows.append({"participant": participant, "session": session, "task": task,
                     "task_index": m0.get("task_index"), "mode": m0.get("mode"),
                     "assistant": m0.get("assistant_label") or "", "assistant_key": m0.get("assistant_key") or "",
                     "version": m0.get("assistant_version") or "", "n_trials": len(metas) - len(catch), **agg})
    df = pd.DataFrame(rows)
    if len(df):
        scored = df[df["mode"] != "coaching"]
        max_r, max_c = float(scored["recoveries"].max()), float(scored["crashes"].max())
        df["score"] = np.nan
        df.loc[scored.index, "score"] = metrics.score(scored, max_r, max_c)
        df = df.sort_values(["participant", "session", "task_index"]).reset_index(drop=True)
    return df


def wilcoxon_tests(df: pd.DataFrame) -> pd.DataFrame:
    """Signed-rank tests of the score: S1T1 vs S2T1 and S2T1 vs S2T2, paired by participant."""
    def scores(session, task_index):
        s = df[(df["session"] == session) & (df["task_index"] == task_index)]
        return s.set_index("participant")["score"]

    out = []
    for label, a, b in (("S1T1 vs S2T1", (1, 0), (2, 0)), ("S2T1 vs S2T2", (2, 0), (2, 1))):
        x, y = scores(*a), scores(*b)
        common = x.index.intersection(y.index)
        diff = (y[common] - x[common]).to_numpy(float)
        p, note = float("nan"), ""
        if diff.size < 2:
            note = "n < 2"
        elif np.all(diff == 0):
            note = "all differences zero"
        else:
            p = float(stats.wilcoxon(diff).pvalue)
        out.append({"comparison": label, "n": int(diff.size), "median_first": float(np.median(x[common])) if diff.size else np.nan,
                    "median_second": float(np.median(y[common])) if diff.size else np.nan,
                    "median_diff": float(np.median(diff)) if diff.size else np.nan, "wilcoxon_p": p, "note": note})
    return pd.DataFrame(out)


def follow_table(tasks: dict) -> pd.DataFrame:
    rows = []
    for (participant, session, task), (frame, metas) in tasks.items():
        if not metas or metas[0].get("mode") != "assisted" or "arrow" not in frame:
            continue
        dt = float(metas[0]["dt_s"])
        catch = {m["trial_index"] for m in metas if m.get("catch")}
        for kind, sel in (("normal", ~frame["trial"].isin(catch)), ("catch", frame["trial"].isin(catch))):
            f = frame[sel]
            if len(f):
                rows.append({"participant": participant, "session": session, "task": task, "trials": kind,
                             "assistant": metas[0].get("assistant_label"), "version": metas[0].get("assistant_version"),
                             **follow_stats(f, dt)})
    return pd.DataFrame(rows)


def disagreement_table(tasks: dict) -> pd.DataFrame:
    per_person = []
    for (participant, session, task), (frame, metas) in tasks.items():
        if not metas or metas[0].get("mode") != "coaching":
            continue
        per_person.append({"participant": participant, "assistant": metas[0].get("assistant_label"),
                           "samples_per_trial": float(np.mean([m.get("disagreements", 0) for m in metas])),
                           "steps_per_trial": float(frame.groupby("trial")["triggered"].sum().mean())})
    pp = pd.DataFrame(per_person)
    if not len(pp):
        return pd.DataFrame(columns=["assistant", "participants", "samples_mean", "samples_sd", "steps_mean", "steps_sd"])
    g = pp.groupby("assistant")
    return pd.DataFrame({"participants": g.size(), "samples_mean": g["samples_per_trial"].mean(),
                         "samples_sd": g["samples_per_trial"].std(ddof=1), "steps_mean": g["steps_per_trial"].mean(),
                         "steps_sd": g["steps_per_trial"].std(ddof=1)}).reset_index()


def survey_table(root: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    rows, prefs = [], []
    for path in sorted(Path(root).glob("*/survey.json")):
        s = json.loads(path.read_text())
        for t in s["tasks"]:
            rows.append({"participant": s["participant"], "assistant": t["assistant_label"],
                         "version": t["assistant_version"], "session": t["session"], "task": t["task"],
                         "impact": t["impact"], "trust": t["trust"]})
        prefs.append({"participant": s["participant"], "preferred": s["preferred"]["assistant_label"],
                      "preferred_version": s["preferred"]["assistant_version"]})
    df = pd.DataFrame(rows)
    if not len(df):
        return df, pd.DataFrame(prefs)
    g = df.groupby(["assistant", "version"])
    table = pd.DataFrame({"n": g.size(), "impact_mean": g["impact"].mean(), "impact_sd": g["impact"].std(ddof=1),
                          "trust_mean": g["trust"].mean(), "trust_sd": g["trust"].std(ddof=1)}).reset_index()
    p = pd.DataFrame(prefs)
    counts = p.groupby(["preferred", "preferred_version"]).size().rename("preferred_by").reset_index()
    table = table.merge(counts, how="left", left_on=["assistant", "version"],
                        right_on=["preferred", "preferred_version"]).drop(columns=["preferred", "preferred_version"])
    table["preferred_by"] = table["preferred_by"].fillna(0).astype(int)
    return table, p


def differences(df: pd.DataFrame) -> pd.DataFrame:
    """Assisted − solo of the same participant and session, per assisted task."""
    rows = []
    for (participant, session), g in df.groupby(["participant", "session"]):
        solo = g[g["mode"] == "solo"]
        if not len(solo):
            continue
        s = solo.iloc[0]
        for _, a in g[g["mode"] == "assisted"].iterrows():
            rows.append({"participant": participant, "session": session, "task": a["task"],
                         "assistant": a["assistant"], "version": a["version"],
                         **{m: float(a[m] - s[m]) for m in DIFF_METRICS}})
    return pd.DataFrame(rows)


def difference_figure(diff: pd.DataFrame, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = list(dict.fromkeys(zip(diff["session"], diff["task"])))
    fig, axes = plt.subplots(1, max(len(tasks), 1), figsize=(5 * max(len(tasks), 1), 4), squeeze=False)
    for ax, (session, task) in zip(axes[0], tasks):
        d = diff[(diff["session"] == session) & (diff["task"] == task)]
        means = d.groupby("assistant")[list(DIFF_METRICS)].mean()
        x = np.arange(len(DIFF_METRICS))
        width = 0.8 / max(len(means), 1)
        hatches = ["", "//", "..", "xx"]
        for k, ((label, row), style) in enumerate(zip(means.iterrows(), figures.series_styles(len(means)))):
            ax.bar(x + k * width, row.to_numpy(float), width, label=label, color=style["color"],
                   hatch=hatches[(k // len(figures.OKABE_ITO)) % len(hatches)], edgecolor="white")
        ax.axhline(0, color="k", lw=0.5)
        ax.set_xticks(x + 0.4 - width / 2, DIFF_TICKS, rotation=60, ha="right", fontsize=7)
        ax.set_xlabel("metric")
        ax.set_ylabel("assisted − solo (in each metric's unit)")
        ax.set_title(f"session {session}: {task} − solo", fontsize=9)
        ax.legend(fontsize=7)
    fig.tight_layout()
    figures.save(fig, path)


# ---------------------------------------------------------------------------------------------
# The report

def human_ai_report(root_dir, out_dir) -> dict:
    """Write the study's tables, figure and report.md; returns their paths and headline numbers."""
    root, out = Path(root_dir), Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tasks = load_tasks(root)
    if not tasks:
        raise ValueError(f"no finished study trials under {root}")
    df = task_table(tasks)
    wil = wilcoxon_tests(df)
    fol = follow_table(tasks)
    dis = disagreement_table(tasks)
    sur, prefs = survey_table(root)
    diff = differences(df)
    paths = {}
    for name, table in (("task_metrics", df), ("wilcoxon", wil), ("follow", fol), ("disagreements", dis),
                        ("survey", sur), ("survey_preferences", prefs), ("differences", diff)):
        paths[name] = out / f"{name}.csv"
        table.to_csv(paths[name], index=False)
    if len(diff):
        paths["differences_png"] = out / "differences.png"
        difference_figure(diff, paths["differences_png"])
    normal = fol[fol["trials"] == "normal"] if len(fol) else fol
    catch = fol[fol["trials"] == "catch"] if len(fol) else fol
    overall_follow = (normal["followed"].sum() / normal["episodes"].sum()) if len(normal) and normal["episodes"].sum() else float("nan")
    catch_follow = (catch["followed"].sum() / catch["episodes"].sum()) if len(catch) and catch["episodes"].sum() else float("nan")
    score_cols = ["participant", "session", "task", "assistant", "version", "crashes", "recoveries", "pct_destab",
                  "pct_anticip", "mean_abs_theta_deg", "score"]
    mean_diff = diff.groupby(["session", "task", "assistant"])[list(DIFF_METRICS)].mean().reset_index() if len(diff) else diff
    md = [f"# Human-subject study report ({root})\n",
          f"{df['participant'].nunique()} participants, {len(df)} participant-task rows.\n",
          "## Score (paper Eq. 2) per participant and task\n", markdown(df[[c for c in score_cols if c in df]], digits=3, index=False) + "\n",
          "## Wilcoxon signed-rank tests of the score\n", markdown(wil, digits=3, index=False) + "\n",
          f"## Suggestion following ({int(FOLLOW_WINDOW_S * 1000)}-ms window applied)\n",
          f"Overall follow rate (non-catch trials): {overall_follow:.3f}; in catch trials (random arrows): "
          f"{catch_follow:.3f}.\n\n", markdown(fol, digits=3, index=False) + "\n",
          "## Coaching disagreements per assistant (per trial)\n", markdown(dis, digits=3, index=False) + "\n",
          "## Survey\n", markdown(sur, digits=3, index=False) + "\n",
          "## Assisted − solo (same session), mean over participants\n", markdown(mean_diff, digits=3, index=False) + "\n",
          "![differences](differences.png)\n" if len(diff) else ""]
    paths["report_md"] = out / "report.md"
    paths["report_md"].write_text("\n".join(md))
    return {"paths": {k: str(v) for k, v in paths.items()}, "n_participants": int(df["participant"].nunique()),
            "follow_rate": float(overall_follow), "catch_follow_rate": float(catch_follow),
            "wilcoxon": wil.to_dict(orient="records")}


if __name__ == "__main__":
    import sys

    usage = "usage: python -m vip.study_report <study output dir> <report dir>"
    if any(a in ("--help", "-h") for a in sys.argv[1:]):
        print(f"{usage}\n\n{__doc__.strip()}")
        raise SystemExit(0)
    if len(sys.argv) != 3:
        raise SystemExit(usage)
    print(json.dumps(human_ai_report(sys.argv[1], sys.argv[2])["paths"], indent=2))
