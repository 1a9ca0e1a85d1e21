"""Study report from the MLflow store: `python -m vip.report [experiment=vip] [out_dir=...]`
(`study=human_ai`: the human-subject study's report, `vip.study_report`, from its trial files).

Reads the FINISHED cell runs (the newest per resume key), their per-trial metrics and trial logs,
and writes to `out_dir` (and to a report run):
- Table 1: solo pilots (crashes summed over trials, other metrics averaged) — md, csv, tex;
- Table 3: assisted − solo per metric, pilot and assistant, with paired two-tailed t-tests over
  trials, Holm correction per metric across cells, Cohen's d_z and bootstrap 95 % CIs — md, csv, tex;
- a ranking of assistants by crash reduction (then % destab, then mean |θ|);
- figures: Table-3 heatmaps, phase plots per pilot solo vs its best assistant (Fig. 2 style),
  deflection traces of chosen assistants beside a synthetic person (Fig. 1 style), and
  P(destabilizing) / P(corrective) vs |θ| of the solo pilots (Fig. 3 style).
Nothing is computed from live objects: only what the store holds.
"""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import hydra
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from omegaconf import DictConfig  # noqa: E402

from vip import metrics  # noqa: E402
from vip.config import to_container  # noqa: E402
from vip.tables import latex, markdown  # noqa: E402

CONF_DIR = str(Path(__file__).resolve().parent.parent / "conf")
TABLE_METRICS = ["crashes", "pct_destab", "mean_abs_theta_deg", "sd_theta_deg", "mean_abs_omega_deg_s",
                 "rms_omega_deg_s"]
LABELS = {"crashes": "Crashes", "pct_destab": "% destab.", "mean_abs_theta_deg": "μ|θ| (°)",
          "sd_theta_deg": "σ(θ) (°)", "mean_abs_omega_deg_s": "μ|ω| (°/s)", "rms_omega_deg_s": "RMS ω (°/s)"}


def cell_runs(experiment: str, filter_string: str = "") -> pd.DataFrame:
    """The newest FINISHED cell run per resume key: run_id, pilot, assistant, seed, keys."""
    from mlflow.tracking import MlflowClient

    client = MlflowClient()
    exp = client.get_experiment_by_name(experiment)
    if exp is None:
        raise SystemExit(f"vip.report: error: no experiment '{experiment}' in the store; run cells first "
                         "(e.g. make grid)")
    f = "tags.`vip.kind` = 'cell' and attributes.status = 'FINISHED'"
    if filter_string:
        f += f" and {filter_string}"
    runs = client.search_runs([exp.experiment_id], filter_string=f, max_results=50000,
                              order_by=["attributes.start_time DESC"])
    rows, seen = [], set()
    for r in runs:
        t = r.data.tags
        if t.get("vip.resume_key") in seen:
            continue
        seen.add(t.get("vip.resume_key"))
        rows.append({"run_id": r.info.run_id, "pilot": t.get("vip.pilot"), "assistant": t.get("vip.assistant"),
                     "crash_predictor": t.get("vip.crash_predictor"), "seed": int(t.get("vip.seed", 0)),
                     "baseline_key": t.get("vip.baseline_key"), "resume_key": t.get("vip.resume_key")})
    return pd.DataFrame(rows)


def per_trial_table(cells: pd.DataFrame) -> pd.DataFrame:
    """One row per (cell, trial): the per-trial metrics artifact of every cell run."""
    from vip.baseline import read_per_trial
    from mlflow.tracking import MlflowClient

    client = MlflowClient()
    frames = []
    for row in cells.itertuples():
        pt = read_per_trial(client, row.run_id).reset_index()
        for col in ("run_id", "pilot", "assistant", "seed", "baseline_key"):
            pt[col] = getattr(row, col)
        frames.append(pt)
    return pd.concat(frames, ignore_index=True)


def table1(trials: pd.DataFrame) -> pd.DataFrame:
    solo = trials[trials["assistant"] == "none"]
    rows = {p: metrics.aggregate(g[TABLE_METRICS]) for p, g in solo.groupby("pilot")}
    out = pd.DataFrame.from_dict(rows, orient="index")[TABLE_METRICS]
    out["n_trials"] = solo.groupby("pilot").size()
    out.index.name = "pilot"
    return out


def table3(trials: pd.DataFrame) -> pd.DataFrame:
    """Long table: pilot, assistant, metric, diff (assisted − solo aggregates) and paired stats."""
    key = ["baseline_key", "trial"]
    solo = trials[trials["assistant"] == "none"].set_index(key)
    rows = []
    for (pilot, assistant), g in trials[trials["assistant"] != "none"].groupby(["pilot", "assistant"]):
        a = g.set_index(key)
        common = a.index.intersection(solo.index)
        if common.empty:
            continue
        a, s = a.loc[common, TABLE_METRICS], solo.loc[common, TABLE_METRICS]
        a.index = s.index = range(len(common))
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


def ranking(t3: pd.DataFrame) -> pd.DataFrame:
    """Assistants ordered by mean crash difference over pilots, then % destab, then mean |θ|."""
    wide = t3.pivot_table(index="assistant", columns="metric", values="diff", aggfunc="mean")
    wide = wide.sort_values(["crashes", "pct_destab", "mean_abs_theta_deg"])
    wide.insert(0, "rank", range(1, len(wide) + 1))
    wide["n_significant_holm"] = t3[t3["t_p_holm"] < 0.05].groupby("assistant").size().reindex(wide.index).fillna(0)
    return wide


def table3_wide(t3: pd.DataFrame) -> pd.DataFrame:
    """Paper layout: one row per assistant, one column per metric × pilot; '*' = Holm p < 0.05."""
    def cell(r):
        star = "*" if r["t_p_holm"] < 0.05 else ""
        return f"{r['diff']:.0f}{star}" if r["metric"] == "crashes" else f"{r['diff']:.1f}{star}"

    t = t3.assign(text=t3.apply(cell, axis=1))
    wide = t.pivot_table(index="assistant", columns=["metric", "pilot"], values="text", aggfunc="first")
    return wide.reindex(columns=TABLE_METRICS, level=0)


def heatmap(t3: pd.DataFrame, path: Path) -> Path:
    fig, axes = plt.subplots(1, len(TABLE_METRICS), figsize=(3.2 * len(TABLE_METRICS), 0.35 * t3["assistant"].nunique() + 2))
    for ax, m in zip(np.atleast_1d(axes), TABLE_METRICS):
        w = t3[t3["metric"] == m].pivot(index="assistant", columns="pilot", values="diff")
        lim = np.nanmax(np.abs(w.to_numpy())) or 1.0
        im = ax.imshow(w.to_numpy(float), cmap="RdBu_r", vmin=-lim, vmax=lim, aspect="auto")
        ax.set_xticks(range(w.shape[1]), w.columns, rotation=45, ha="right", fontsize=7)
        ax.set_yticks(range(w.shape[0]), w.index if ax is np.atleast_1d(axes)[0] else [], fontsize=7)
        ax.set_title(f"Δ {LABELS[m]}", fontsize=9)
        fig.colorbar(im, ax=ax, shrink=0.7)
    fig.suptitle("assisted − solo (blue = improvement)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def trial_log(run_id: str) -> pd.DataFrame:
    from mlflow.tracking import MlflowClient

    with tempfile.TemporaryDirectory() as tmp:
        return pd.read_parquet(MlflowClient().download_artifacts(run_id, "trials.parquet", tmp))


def phase_plots(cells: pd.DataFrame, rank: pd.DataFrame, out: Path) -> list[Path]:
    """Per pilot: solo vs the best-ranked assistant that flew with it (first seed)."""
    from vip.plots import phase_plot

    paths = []
    for pilot, g in cells.groupby("pilot"):
        seed = g["seed"].min()
        solo = g[(g["assistant"] == "none") & (g["seed"] == seed)]
        helped = g[(g["assistant"] != "none") & (g["seed"] == seed)]
        best = next((a for a in rank.index if a in set(helped["assistant"])), None)
        if solo.empty or best is None:
            continue
        for label, run_id in (("solo", solo["run_id"].iloc[0]),
                              (best, helped[helped["assistant"] == best]["run_id"].iloc[0])):
            path = out / f"phase_{pilot}_{label}.png".replace("/", "_")
            paths.append(phase_plot(trial_log(run_id), path, title=f"{pilot} — {label}"))
    return paths


def deflection_traces(cells: pd.DataFrame, assistants: list[str], person: str, out: Path,
                      seconds: float = 10.0) -> Path | None:
    """Fig. 1 style: deflection over time of the chosen assistants and of a synthetic person."""
    series = []
    who = cells[(cells["pilot"] == person) & (cells["assistant"] == "none")]
    if not who.empty:
        series.append((f"{person} (solo)", trial_log(who["run_id"].iloc[0]), "pilot_action"))
    for a in assistants:
        c = cells[cells["assistant"] == a]
        if not c.empty:
            series.append((f"{a} (suggestions, with {c['pilot'].iloc[0]})", trial_log(c["run_id"].iloc[0]),
                           "assistant_action"))
    if not series:
        return None
    fig, axes = plt.subplots(len(series), 1, figsize=(8, 1.8 * len(series)), sharex=True, squeeze=False)
    for ax, (label, frame, col) in zip(axes[:, 0], series):
        f = frame[(frame["trial"] == frame["trial"].min()) & (frame["t_s"] < seconds)]
        ax.plot(f["t_s"], f[col], lw=0.8)
        ax.set_ylim(-1.05, 1.05)
        ax.set_ylabel("d")
        ax.set_title(label, fontsize=9)
    axes[-1, 0].set_xlabel("time (s)")
    fig.tight_layout()
    path = out / "deflection_traces.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def probability_figure(cells: pd.DataFrame, out: Path) -> Path | None:
    from vip.data.calibration import deflection_probabilities, plot_probabilities

    solo = cells[cells["assistant"] == "none"]
    if solo.empty:
        return None
    probs = {}
    for pilot, g in solo.groupby("pilot"):
        probs[pilot] = deflection_probabilities(pd.concat([trial_log(r) for r in g["run_id"]]))
    return plot_probabilities(probs, out / "deflection_probabilities.png")


def build(cfg: dict) -> dict:
    """Collect, compute and write every table and figure; returns the paths written."""
    import mlflow

    from vip import tracking

    tracking.prepare_store(cfg["tracking"])
    out = Path(cfg["out_dir"])
    out.mkdir(parents=True, exist_ok=True)
    cells = cell_runs(cfg["tracking"].get("experiment", "vip"), cfg.get("filter") or "")
    if cells.empty:
        raise SystemExit("vip.report: error: the store holds no FINISHED cell runs; run cells first (make grid)")
    trials = per_trial_table(cells)
    trials.to_csv(out / "per_trial_metrics.csv", index=False)
    written = {"per_trial": out / "per_trial_metrics.csv"}
    t1 = table1(trials)
    if not t1.empty:
        written.update(_write_table(t1.rename(columns=LABELS), out / "table1_solo_pilots",
                                    "Solo pilots: crashes summed over trials, other metrics averaged"))
    t3 = table3(trials)
    if not t3.empty:
        t3.to_csv(out / "table3_long.csv", index=False)
        written["table3_long"] = out / "table3_long.csv"
        written.update(_write_table(table3_wide(t3), out / "table3_assisted_minus_solo",
                                    "Assisted − solo (lower is better); * Holm-corrected paired t-test p < 0.05"))
        rank = ranking(t3)
        written.update(_write_table(rank, out / "ranking", "Assistants ranked by crash reduction"))
        written["heatmap"] = heatmap(t3, out / "table3_heatmap.png")
        for i, p in enumerate(phase_plots(cells, rank, out)):
            written[f"phase_{i}"] = p
    traces = deflection_traces(cells, list(cfg.get("trace_assistants", [])), cfg.get("trace_person", ""), out)
    if traces:
        written["traces"] = traces
    probs = probability_figure(cells, out)
    if probs:
        written["probabilities"] = probs
    exp_id = tracking.prepare_store(cfg["tracking"])
    with mlflow.start_run(experiment_id=exp_id, run_name="report", tags={"vip.kind": "report"}):
        mlflow.log_metric("n_cells", len(cells))
        mlflow.log_metric("n_trials", len(trials))
        mlflow.log_artifacts(str(out))
    print(f"[vip] report: {len(cells)} cells, {len(trials)} trials → {out}")
    return written


def _write_table(df: pd.DataFrame, stem: Path, caption: str) -> dict:
    df.to_csv(stem.with_suffix(".csv"))
    stem.with_suffix(".md").write_text(f"{caption}\n\n{markdown(df)}\n")
    stem.with_suffix(".tex").write_text(latex(df, caption))
    return {stem.name: stem.with_suffix(".md")}


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="report")
def _hydra_main(cfg: DictConfig):
    c = to_container(cfg)
    study = c.get("study")
    if study:  # `study=<conf/study option>`: that study's report, from the trial files in its out_dir
        from vip.cli import fail
        from vip.study_report import human_ai_report

        root = Path(str(study["out_dir"]))
        expected = "expected the folder a study's sessions wrote (vip.play +study=..., vip.hitl_sim)"
        if not root.is_dir():
            fail("vip.report", f"study.out_dir={str(root)!r} is invalid: no such folder; {expected}")
        try:
            return human_ai_report(root, str(Path(c["out_dir"]) / str(study["name"])))
        except ValueError as e:
            fail("vip.report", f"study.out_dir={str(root)!r} is invalid: {e}; {expected}")
    return build(c)


def main() -> None:
    _hydra_main()


if __name__ == "__main__":
    sys.exit(main())
