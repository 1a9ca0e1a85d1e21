"""Study report from the MLflow store: `python -m vip.report [experiment=vip] [out_dir=...]`
(`study=human_ai`: the human-subject study's report, `vip.study_report`, from its trial files).

Reads the FINISHED cell runs (the newest per resume key), their per-trial metrics and trial logs,
and writes to `out_dir` (and to a report run):
- Table 1: solo pilots (crashes summed over trials, other metrics averaged) — md, csv, tex;
- Table 3 (`vip.differences`): assisted − solo per metric, pilot and assistant, with paired
  two-tailed t-tests over trials, Holm correction per metric across cells, Cohen's d_z and
  bootstrap 95 % CIs — md, csv, tex; and in the paper's layout (assistant × metric, each cell
  Good / Medium / Bad, MARS over VIP) — md, csv, tex;
- a ranking of assistants by crash reduction (then % destab, then mean |θ|);
- Table 3 on each cell's first `paper_n_trials` trials beside Table 3 on all of them, with the
  number of Holm-significant cells of each (`table3_by_n`);
- the agreement with the paper (`vip.paper_agreement`): signs of the paper's Table 3 per metric
  and assistant, and its stated findings re-tested at the store's n (`paper_agreement`);
- figures (styled and saved by `vip.figures`): Table-3 heatmaps, a forest plot of Table 3's
  crash cells with their 95 % CIs, phase plots per pilot solo vs its best assistant (Fig. 2
  style), deflection traces of chosen assistants beside a synthetic person (Fig. 1 style), and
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

from vip import figures, metrics, sensitivity  # noqa: E402
from vip import paper_agreement as pa  # noqa: E402
from vip import profile_agreement  # noqa: E402
from vip.cli import fail  # noqa: E402
from vip.config import CONF_DIR, to_container  # noqa: E402
from vip.data.calibration import deflection_probabilities, plot_probabilities  # noqa: E402
from vip.differences import TABLE_METRICS, first_trials, ranking, table3, trials_per_cell  # noqa: E402
from vip.mlflow_names import Artifact, Tag, where
from vip.plots import phase_plot  # noqa: E402
from vip.study_report import human_ai_report  # noqa: E402
from vip.tables import latex, markdown  # noqa: E402

LABELS = {"crashes": "Crashes", "pct_destab": "% destab.", "mean_abs_theta_deg": "μ|θ| (°)",
          "sd_theta_deg": "σ(θ) (°)", "mean_abs_omega_deg_s": "μ|ω| (°/s)", "rms_omega_deg_s": "RMS ω (°/s)"}
DIFF_LABELS = {"crashes": "Δ crashes (count, summed over trials)", "pct_destab": "Δ % destab. (percentage points)",
               **{m: f"Δ {LABELS[m]}" for m in TABLE_METRICS[2:]}}


def cell_runs(experiment: str, filter_string: str = "") -> pd.DataFrame:
    """The newest FINISHED cell run per pilot × assistant × crash predictor × seed × rule: run_id,
    pilot, assistant, seed, keys and the assistant's `_target_` (what family it belongs to). Newest
    per cell, not per resume key: a retrained assistant or a longer trial count makes new cells
    (new keys) beside the old ones, and the report describes the newest."""
    from mlflow.tracking import MlflowClient

    client = MlflowClient()
    exp = client.get_experiment_by_name(experiment)
    if exp is None:
        raise SystemExit(f"vip.report: error: no experiment '{experiment}' in the store; run cells first "
                         "(e.g. make grid)")
    f = f"{where(Tag.KIND, 'cell')} and attributes.status = 'FINISHED'"
    if filter_string:
        f += f" and {filter_string}"
    runs = client.search_runs([exp.experiment_id], filter_string=f, max_results=50000,
                              order_by=["attributes.start_time DESC"])
    rows, seen = [], set()
    for r in runs:
        t = r.data.tags
        if t.get(Tag.RESUME_KEY) in seen:
            continue
        seen.add(t.get(Tag.RESUME_KEY))
        rows.append({"run_id": r.info.run_id, "artifact_uri": r.info.artifact_uri,
                     "pilot": t.get(Tag.PILOT), "assistant": t.get(Tag.ASSISTANT),
                     "crash_predictor": t.get(Tag.CRASH_PREDICTOR), "seed": int(t.get(Tag.SEED, 0)),
                     "baseline_key": t.get(Tag.BASELINE_KEY), "resume_key": t.get(Tag.RESUME_KEY),
                     "assistant_target": r.data.params.get("assistant._target_", ""),
                     "assistant_model": r.data.params.get("assistant.model", ""),
                     "start_time": r.info.start_time,
                     **{c: _param(r.data.params, k, c) for c, k in sensitivity.PARAM_KEYS.items()}})
    cells = pd.DataFrame(rows)
    if cells.empty:
        return cells
    newest = cells.drop_duplicates(["pilot", "assistant", "crash_predictor", "seed", *sensitivity.RULE_COLUMNS])
    if len(newest) < len(cells):
        print(f"[vip.report] {experiment}: {len(cells) - len(newest)} older cell runs superseded by newer runs "
              "of the same pilot, assistant and rule (a retrained model or another trial count)")
    return newest.reset_index(drop=True)


def _param(params: dict, key: str, column: str):
    """A rule parameter of a cell run (a run logged before it existed: that key's old default)."""
    old_defaults = {"follow": "lagged", "ref_frame_rate_hz": "60.0"}
    value = params.get(key, old_defaults.get(column))
    return value if column == "follow" else float(value)


def one_rule(cells: pd.DataFrame) -> tuple[pd.DataFrame, str]:
    """The cells of the newest run's pilot-response rule, and a note when the experiment holds
    others (Table 3 never pools trials flown under different rules)."""
    labelled = sensitivity.with_rules(cells)
    newest = labelled.sort_values("start_time").iloc[-1]["rule"]
    others = sorted(set(labelled["rule"]) - {newest})
    note = (f"the experiment also holds cells of {', '.join(others)}; this report uses '{newest}' (the newest; "
            "select another with filter=\"params.`trial.follow` = '...'\")") if others else ""
    return cells[labelled["rule"].to_numpy() == newest], note


def solo_checks(cells: pd.DataFrame) -> dict[str, str]:
    """assistant → "pass" | "fail" for the assistants whose registered model records a solo check
    (RL and imitation assistants); a model that cannot fly alone is marked, never silently ranked."""
    from vip import registry  # lazy: mlflow (~2.5 s); --help and study= reports never load it

    out = {}
    for a, model in dict(zip(cells["assistant"], cells["assistant_model"])).items():
        if not model:
            continue
        try:
            verdict = registry.solo_check(model)
        except Exception:  # the model's registry is not this store's: nothing to mark
            verdict = None
        if verdict:
            out[a] = verdict
    return out


def per_trial_table(cells: pd.DataFrame) -> pd.DataFrame:
    """One row per (cell, trial): the per-trial metrics artifact of every cell run."""
    from vip.baseline import read_per_trial  # lazy: mlflow, as in solo_checks
    from mlflow.tracking import MlflowClient

    client = MlflowClient()
    frames = []
    for row in cells.itertuples():
        pt = read_per_trial(client, row.run_id, row.artifact_uri).reset_index()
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


def table3_wide(t3: pd.DataFrame, alpha: float) -> pd.DataFrame:
    """Paper layout: one row per assistant, one column per metric × pilot; '*' = Holm p < alpha."""
    def cell(r):
        star = "*" if r["t_p_holm"] < alpha else ""
        return f"{r['diff']:.0f}{star}" if r["metric"] == "crashes" else f"{r['diff']:.1f}{star}"

    t = t3.assign(text=t3.apply(cell, axis=1))
    wide = t.pivot_table(index="assistant", columns=["metric", "pilot"], values="text", aggfunc="first")
    return wide.reindex(columns=TABLE_METRICS, level=0)


def table3_paper_layout(t3: pd.DataFrame, alpha: float) -> pd.DataFrame:
    """The paper's Table 3 layout: one row per assistant, one column per metric, each cell
    "G / M / B" of the MARS twins over (in a second line) the VIP twins; '*' = Holm p < alpha,
    '–' = not run."""
    def value(a: str, m: str, pilot: str) -> str:
        r = t3[(t3["assistant"] == a) & (t3["metric"] == m) & (t3["pilot"] == pilot)]
        if r.empty:
            return "–"
        r = r.iloc[0]
        text = f"{r['diff']:.0f}" if m == "crashes" else f"{r['diff']:.1f}"
        return text + ("*" if r["t_p_holm"] < alpha else "")

    rows = {}
    for a in dict.fromkeys(t3["assistant"]):
        rows[a] = {LABELS[m]: "<br>".join(" / ".join(value(a, m, f"{g}_{task}") for g in ("good", "med", "bad"))
                                          for task in ("mars", "vip")) for m in TABLE_METRICS}
    out = pd.DataFrame.from_dict(rows, orient="index")
    out.index.name = "assistant"
    return out


def heatmap(t3: pd.DataFrame, path: Path) -> Path:
    fig, axes = plt.subplots(1, len(TABLE_METRICS), figsize=(3.2 * len(TABLE_METRICS), 0.35 * t3["assistant"].nunique() + 2))
    for ax, m in zip(np.atleast_1d(axes), TABLE_METRICS):
        w = t3[t3["metric"] == m].pivot(index="assistant", columns="pilot", values="diff")
        lim = np.nanmax(np.abs(w.to_numpy())) or 1.0
        im = ax.imshow(w.to_numpy(float), cmap="RdBu_r", vmin=-lim, vmax=lim, aspect="auto")
        first = ax is np.atleast_1d(axes)[0]
        ax.set_xticks(range(w.shape[1]), w.columns, rotation=45, ha="right", fontsize=7)
        ax.set_yticks(range(w.shape[0]), w.index if first else [], fontsize=7)
        ax.set_xlabel("pilot", fontsize=8)
        if first:
            ax.set_ylabel("assistant", fontsize=8)
        ax.set_title(f"Δ {LABELS[m]}", fontsize=9)
        fig.colorbar(im, ax=ax, shrink=0.7).set_label(DIFF_LABELS[m], fontsize=7)
    fig.suptitle("assisted − solo (blue = improvement)")
    fig.tight_layout()
    return figures.save(fig, path)


def forest_plot(t3: pd.DataFrame, alpha: float, path: Path, order: list[str] | None = None,
                failed: list[str] = ()) -> Path | None:
    """Table 3's crash cells as a forest plot: per assistant (in `order`, e.g. the ranking's) and
    pilot the mean paired crash difference per trial with its bootstrap 95 % CI, the interval
    Table 3's crash cell (that mean times n) is tested on; filled markers are Holm-significant,
    † marks the assistants that failed their solo check, as in Table 3."""
    d = t3[t3["metric"] == "crashes"]
    if d.empty:
        return None
    paper = [f"{g}_{task}" for task in ("mars", "vip") for g in ("good", "med", "bad")]
    present = set(d["pilot"])
    pilots = [p for p in paper if p in present] + sorted(present - set(paper))
    assistants = [a for a in (order or []) if a in set(d["assistant"])]
    assistants += sorted(set(d["assistant"]) - set(assistants))
    cell = d.set_index(["assistant", "pilot"])
    step = 0.8 / len(pilots)
    fig, ax = plt.subplots(figsize=(8.5, 0.32 * len(assistants) * max(1.0, len(pilots) / 3) + 1.6))
    handles = []
    for j, (pilot, style) in enumerate(zip(pilots, figures.series_styles(len(pilots)))):
        rows = [(i, cell.loc[(a, pilot)]) for i, a in enumerate(assistants) if (a, pilot) in cell.index]
        y = np.array([i + (j - (len(pilots) - 1) / 2) * step for i, _ in rows])
        mean = np.array([r["mean_trial_diff"] for _, r in rows], float)
        lo = np.array([r["ci_low"] for _, r in rows], float)
        hi = np.array([r["ci_high"] for _, r in rows], float)
        sig = np.array([r["t_p_holm"] < alpha for _, r in rows], bool)
        ax.errorbar(mean, y, xerr=[mean - lo, hi - mean], fmt="none", ecolor=style["color"], elinewidth=0.9,
                    capsize=1.5)
        for filled in (True, False):
            k = sig == filled
            ax.plot(mean[k], y[k], linestyle="none", marker=style["marker"], markersize=4, color=style["color"],
                    markerfacecolor=style["color"] if filled else "white")
        handles.append(plt.Line2D([], [], linestyle="none", marker=style["marker"], color=style["color"],
                                  markersize=4, label=pilot))
    ax.axvline(0.0, color="0.3", linewidth=0.8, linestyle="--")
    ax.set_yticks(range(len(assistants)), [f"{a} †" if a in failed else a for a in assistants], fontsize=7)
    ax.set_ylim(len(assistants) - 0.5, -0.5)
    ax.set_ylabel("assistant")
    ax.set_xlabel(f"crashes per trial, assisted − solo (count; mean and bootstrap 95 % CI, "
                  f"n = {trials_per_cell(d)} paired trials)")
    handles += [plt.Line2D([], [], linestyle="none", marker="o", color="0.3", markersize=4,
                           label=f"filled: Holm p < {alpha:g}"),
                plt.Line2D([], [], linestyle="none", marker="o", color="0.3", markerfacecolor="white", markersize=4,
                           label="open: not significant")]
    ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    ax.set_title("Table 3, crashes: assisted − solo per assistant and pilot (negative = fewer crashes)", fontsize=9)
    fig.tight_layout()
    return figures.save(fig, path)


def trial_log(run_id: str) -> pd.DataFrame:
    from mlflow.tracking import MlflowClient

    with tempfile.TemporaryDirectory() as tmp:
        return pd.read_parquet(MlflowClient().download_artifacts(run_id, Artifact.TRIAL_LOG, tmp))


def phase_plots(cells: pd.DataFrame, rank: pd.DataFrame, out: Path) -> list[Path]:
    """Per pilot: solo vs the best-ranked assistant that flew with it (first seed)."""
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
    styles = figures.series_styles(len(series))
    for ax, (label, frame, col), style in zip(axes[:, 0], series, styles):
        f = frame[(frame["trial"] == frame["trial"].min()) & (frame["t_s"] < seconds)]
        ax.plot(f["t_s"], f[col], lw=0.8, color=style["color"], linestyle=style["linestyle"])
        ax.set_ylim(-1.05, 1.05)
        ax.set_ylabel(("joystick" if col == "pilot_action" else "suggested") + " deflection\nd (−1…1)", fontsize=8)
        ax.set_title(label, fontsize=9)
    axes[-1, 0].set_xlabel("time (s)")
    fig.tight_layout()
    return figures.save(fig, out / "deflection_traces.png")


def probability_figure(cells: pd.DataFrame, out: Path) -> Path | None:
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

    from vip import tracking  # lazy: mlflow, as in solo_checks

    tracking.prepare_store(cfg["tracking"])
    compare_to = cfg.get("compare_to")
    out = Path(cfg["out_dir"])
    cells = cell_runs(cfg["tracking"].get("experiment", "vip"), cfg.get("filter") or "")
    if cells.empty:
        raise SystemExit("vip.report: error: the store holds no FINISHED cell runs; run cells first (make grid)")
    try:  # after the store's check, so a store without cells leaves no empty report folder
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        fail("vip.report", f"out_dir={str(out)!r} is invalid: the folder cannot be created ({e.strerror})")
    cells, note = one_rule(cells)
    if note:
        print(f"[vip] report: {note}")
    checks = solo_checks(cells)
    failed = sorted(a for a, v in checks.items() if v != "pass")
    trials = per_trial_table(cells)
    # in cell order, not the store's (which follows when each job finished): two stores of equal
    # seeds give equal files but for the run ids
    trials.sort_values(["pilot", "assistant", "seed", "trial"], kind="stable").to_csv(
        out / "per_trial_metrics.csv", index=False)
    written = {"per_trial": out / "per_trial_metrics.csv"}
    t1 = table1(trials)
    if not t1.empty:
        written.update(_write_table(t1.rename(columns=LABELS), out / "table1_solo_pilots",
                                    "Solo pilots: crashes summed over trials, other metrics averaged"))
    alpha = cfg["alpha"]
    t3 = table3(trials)
    n_label = f"n = {trials_per_cell(t3)} trials per cell"
    if not t3.empty:
        t3.to_csv(out / "table3_long.csv", index=False)
        written["table3_long"] = out / "table3_long.csv"
        wide = table3_wide(t3, alpha).rename(index={a: f"{a} †" for a in failed})
        dagger = (f"; † the assistant failed its solo check (it cannot fly the pendulum alone: "
                  f"{', '.join(failed)})") if failed else ""
        written.update(_write_table(wide, out / "table3_assisted_minus_solo",
                                    f"Assisted − solo (lower is better), {n_label}; * Holm-corrected paired "
                                    f"t-test p < {alpha:g}{dagger}"))
        layout = table3_paper_layout(t3, alpha).rename(index={a: f"{a} †" for a in failed})
        written.update(_write_table(layout, out / "table3_paper_layout",
                                    f"Assisted − solo in the paper's layout, {n_label}: each cell Good / Medium / Bad "
                                    f"twin, MARS twins on the first line, VIP twins on the second; * Holm-corrected "
                                    f"paired t-test p < {alpha:g}{dagger}", align="c"))
        rank = ranking(t3, alpha)
        rank["solo_check"] = [checks.get(a, "") for a in rank.index]
        written.update(_write_table(rank, out / "ranking", f"Assistants ranked by crash reduction, {n_label}"))
        written["heatmap"] = heatmap(t3, out / "table3_heatmap.png")
        forest = forest_plot(t3, alpha, out / "table3_crash_forest.png", list(rank.index), failed)
        if forest:
            written["forest"] = forest
        for i, p in enumerate(phase_plots(cells, rank, out)):
            written[f"phase_{i}"] = p
    agreement = pa.sign_agreement(t3, alpha)
    evidence = pa.Evidence(trials, t3, assistant_families(cells, cfg["assistant_families"]), alpha,
                           cfg["alike_within"])
    paper_n = cfg["paper_n_trials"]
    written.update(write_paper_agreement(agreement, pa.findings(evidence), n_label, paper_n, alpha, out))
    by_n, summary = write_table3_by_n(table3(first_trials(trials, paper_n)), t3, paper_n,
                                      int(trials.groupby("run_id").size().max()), alpha, out)
    written.update(by_n)
    if compare_to and not t3.empty:
        written["profile_agreement"] = profile_agreement.write(out, compare_to, out, ("this store", str(compare_to)))
    if failed:
        print(f"[vip] report: failed their solo check (marked † in Table 3, solo_check in the ranking): "
              f"{', '.join(failed)}")
    written.update(sensitivity_report(cfg, out / "sensitivity"))
    traces = deflection_traces(cells, list(cfg.get("trace_assistants", [])), cfg.get("trace_person", ""), out)
    if traces:
        written["traces"] = traces
    probs = probability_figure(cells, out)
    if probs:
        written["probabilities"] = probs
    source = cfg["tracking"].get("experiment", "vip")  # the report's own run goes to `report_experiment`
    exp_id = tracking.prepare_store({**cfg["tracking"], "experiment": cfg.get("report_experiment") or source})
    with mlflow.start_run(experiment_id=exp_id, run_name=f"report {source}",
                          tags={Tag.KIND: "report", Tag.SOURCE_EXPERIMENT: source}):
        mlflow.log_metric("n_cells", len(cells))
        mlflow.log_metric("n_trials", len(trials))
        mlflow.log_metrics(summary["metrics"])
        mlflow.log_artifacts(str(out))
    print(f"[vip] report: {len(cells)} cells, {len(trials)} trials → {out}")
    print(f"[vip] report: {summary['line']}")
    return written


def sensitivity_report(cfg: dict, out: Path) -> dict:
    """The sensitivity experiment's figure and tables (`vip.sensitivity`), when the store holds it."""
    from mlflow.tracking import MlflowClient

    name = cfg.get("sensitivity_experiment")
    if not name or MlflowClient().get_experiment_by_name(name) is None:
        return {}
    cells = cell_runs(name)
    if cells.empty:
        return {}
    trials = per_trial_table(cells)
    for c in sensitivity.RULE_COLUMNS:
        trials[c] = trials["run_id"].map(dict(zip(cells["run_id"], cells[c])))
    written = sensitivity.write(trials, assistant_families(cells, cfg["assistant_families"]), cfg["alpha"],
                                cfg["alike_within"], out)
    print(f"[vip] report: sensitivity, {len(cells)} cells under {trials.groupby(list(sensitivity.RULE_COLUMNS)).ngroups} "
          f"rules → {out}")
    return written


def assistant_families(cells: pd.DataFrame, families: dict[str, str]) -> dict[str, str]:
    """assistant → family, the family whose module (conf/report.yaml `assistant_families`) holds
    the assistant's `_target_`; assistants of no listed family are left out."""
    module = {a: t.rpartition(".")[0] for a, t in zip(cells["assistant"], cells["assistant_target"])}
    return {a: f for a, m in module.items() for f, fm in families.items() if m == fm}


def _p(p: float) -> str:
    return "" if pd.isna(p) else f"{p:.2g}"


def write_paper_agreement(agreement: pd.DataFrame, found: pd.DataFrame, n_label: str, paper_n: int, alpha: float,
                          out: Path) -> dict:
    """paper_agreement.md (signs per metric × assistant, findings), paper_agreement.csv (the
    shares, long), paper_agreement_cells.csv (each cell) and paper_findings.csv."""
    shares = pa.agreement_shares(agreement)
    agreement.to_csv(out / "paper_agreement_cells.csv", index=False)
    shares.to_csv(out / "paper_agreement.csv", index=False)
    found.to_csv(out / "paper_findings.csv")
    text = shares.apply(lambda r: "not run" if r["n_cells"] == 0 else
                        f"{r['n_match']}/{r['n_cells']} ({r['share']:.0%})", axis=1)
    wide = shares.assign(text=text).pivot(index="metric", columns="assistant", values="text")
    order = list(dict.fromkeys(agreement["assistant"]))
    wide = wide.reindex(index=TABLE_METRICS + [pa.ALL], columns=order + [pa.ALL])
    zeros = agreement[agreement["paper"] == 0]
    zero_cells = ", ".join(f"{r.assistant} {r.metric} {r.pilot}" for r in zeros.itertuples()) or "none"
    shown = found.assign(p=found["p"].map(_p), n=found["n"].astype(str) + " " + found["n_of"]).drop(columns="n_of")
    shown = shown.rename(columns={"paper_p": "paper's p"})
    verdicts = found["verdict"].value_counts()
    md = [
        f"# Agreement with the paper's Table 3 and stated findings ({n_label}; the paper: {paper_n})\n",
        f"## Signs of Table 3 ({n_label})\n",
        "Share of the paper's Table-3 cells (assistant × twin × metric) whose assisted − solo difference in the "
        "store has the paper's sign, as agreeing / cells run, per metric and assistant. A paper value of exactly 0 "
        f"(here: {zero_cells}) agrees when the store's difference is 0 or not Holm-significant (p ≥ {alpha:g}); "
        "a store difference of 0 against a non-zero paper value disagrees. Magnitudes are not compared: crashes "
        "are summed over a cell's trials.\n",
        markdown(wide) + "\n",
        f"## The paper's findings, re-tested ({n_label}; α = {alpha:g})\n",
        "Each finding stated in §5.1 (and Table 3's caption) with the test it is checked by; a test holds only in "
        f"the paper's direction and, where it has a p, at p < {alpha:g}. \"not run\": a cell it needs is not in "
        "the store. " + ", ".join(f"{v}: {k}" for v, k in verdicts.items()) + ".\n",
        markdown(shown) + "\n",
    ]
    (out / "paper_agreement.md").write_text("\n".join(md))
    return {"paper_agreement": out / "paper_agreement.md"}


def write_table3_by_n(small: pd.DataFrame, full: pd.DataFrame, paper_n: int, trials_per_run: int, alpha: float,
                      out: Path) -> tuple[dict, dict]:
    """Table 3 on trials 0..paper_n-1 of every cell (`small`) beside Table 3 on all of them
    (`full`): table3_by_n.md/.csv and the report's summary line; only a note when the cell runs
    hold no more than paper_n trials (the two tables would be the same)."""
    n_small, n_full = trials_per_cell(small), trials_per_cell(full)
    path = out / "table3_by_n.md"
    if full.empty or trials_per_run <= paper_n:
        line = (f"Table 3 at n = {n_full} trials per cell only: the cell runs hold {trials_per_run} trials each, "
                f"no more than the paper's {paper_n}")
        path.write_text(f"# Table 3 by number of trials per cell\n\n{line}; table3_assisted_minus_solo.md is "
                        "that table.\n")
        (out / "table3_by_n.csv").unlink(missing_ok=True)  # a larger store's, from an earlier report
        return {"table3_by_n": path}, {"line": line, "metrics": {}}
    both = pd.concat([small.assign(n_trials=int(small["n"].max())), full.assign(n_trials=int(full["n"].max()))])
    both.to_csv(out / "table3_by_n.csv", index=False)
    key = ["assistant", "pilot", "metric"]
    pair = small.merge(full, on=key, suffixes=("_small", "_full"))
    sig = lambda p: p < alpha  # noqa: E731
    count = pair.assign(s=sig(pair["t_p_holm_small"]), f=sig(pair["t_p_holm_full"]),
                        same=np.sign(pair["diff_small"]) == np.sign(pair["diff_full"]))
    per = count.groupby("metric")[["s", "f", "same"]].sum().reindex(TABLE_METRICS)
    per.insert(0, "cells", count.groupby("metric").size().reindex(TABLE_METRICS))
    per.loc[pa.ALL] = per.sum()
    per = per.astype(int).rename(columns={"s": f"Holm p < {alpha:g} at n = {n_small}",
                                          "f": f"Holm p < {alpha:g} at n = {n_full}",
                                          "same": "same sign at both n"})
    agree = {n: pa.agreement_shares(pa.sign_agreement(t, alpha)).query("metric == 'all' and assistant == 'all'")
             .iloc[0] for n, t in ((n_small, small), (n_full, full))}

    def cell(r, side):
        star = "*" if r[f"t_p_holm_{side}"] < alpha else ""
        return f"{r[f'diff_{side}']:.{0 if r['metric'] == 'crashes' else 1}f}{star}"

    wide = pd.concat([pair.assign(n=f"n = {n}", text=pair.apply(cell, axis=1, side=side))
                      for n, side in ((n_small, "small"), (n_full, "full"))])
    wide["row"] = wide["assistant"] + " / " + wide["pilot"]
    wide = wide.pivot_table(index="row", columns=["metric", "n"], values="text", aggfunc="first")
    wide = wide.reindex(columns=pd.MultiIndex.from_product([TABLE_METRICS, [f"n = {n_small}", f"n = {n_full}"]]))
    wide.columns = [f"{LABELS[m]} {n}" for m, n in wide.columns]
    wide.index.name = "assistant / pilot"
    line = (f"Holm-significant Table-3 cells: {per.iloc[-1, 1]} of {per.iloc[-1, 0]} at n = {n_small} trials per "
            f"cell, {per.iloc[-1, 2]} at n = {n_full}")
    md = [f"# Table 3 at n = {n_small} and at n = {n_full} trials per cell\n",
          f"Trials pair across cells by index, so trials 0–{paper_n - 1} of every cell are the "
          f"paper-sized study (n = {n_small}) inside the store's (n = {n_full}). Holm correction per metric across "
          f"the cells of each n; * = Holm-corrected paired t-test p < {alpha:g}. {line}.\n",
          markdown(per) + "\n",
          "Sign agreement with the paper's Table 3: " + "; ".join(
              f"n = {n}: {int(a['n_match'])} of {int(a['n_cells'])} cells" for n, a in agree.items()) + ".\n",
          f"## Assisted − solo, n = {n_small} beside n = {n_full}\n", markdown(wide) + "\n"]
    path.write_text("\n".join(md))
    metrics_ = {"n_significant_holm_small_n": float(per.iloc[-1, 1]),
                "n_significant_holm_full_n": float(per.iloc[-1, 2])}
    return {"table3_by_n": path}, {"line": line, "metrics": metrics_}


def _write_table(df: pd.DataFrame, stem: Path, caption: str, align: str = "r") -> dict:
    df.to_csv(stem.with_suffix(".csv"))
    stem.with_suffix(".md").write_text(f"{caption}\n\n{markdown(df)}\n")
    stem.with_suffix(".tex").write_text(latex(df, caption, align=align))
    return {stem.name: stem.with_suffix(".md")}


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="report")
def _hydra_main(cfg: DictConfig):
    c = to_container(cfg)
    study = c.get("study")
    if study:  # `study=<conf/study option>`: that study's report, from the trial files in its out_dir
        root = Path(str(study["out_dir"]))
        expected = "expected the folder a study's sessions wrote (vip.play +study=..., vip.hitl_sim)"
        if not root.is_dir():
            fail("vip.report", f"study.out_dir={str(root)!r} is invalid: no such folder; {expected}")
        try:
            return human_ai_report(root, str(Path(c["out_dir"]) / str(study["name"])))
        except ValueError as e:
            fail("vip.report", f"study.out_dir={str(root)!r} is invalid: {e}; {expected}")
    if c.get("compare_to"):  # checked before any work, so a wrong folder costs nothing
        try:
            profile_agreement.read_table3(c["compare_to"])
        except (FileNotFoundError, ValueError) as e:
            fail("vip.report", str(e))
    return build(c)


def main() -> None:
    _hydra_main()


if __name__ == "__main__":
    sys.exit(main())
