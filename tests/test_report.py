"""The report reads only the store, and its numbers match a recomputation from the trial logs."""
import os
import signal
import subprocess
import sys
import time

import mlflow
import numpy as np
import pandas as pd
import pytest

from tests.report_checks import compile_tex, markdown_table_problems
from vip import figures, metrics

ENV = {**os.environ, "MLFLOW_DISABLE_TELEMETRY": "true"}


def run(tmp_path, module, *args, **kw):
    return subprocess.run([sys.executable, "-m", module, *args], cwd=tmp_path, env=ENV, capture_output=True,
                          text=True, timeout=300, **kw)


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("report")
    r = run(tmp, "vip.run", "-m", "experiment=smoke", "trial.duration_s=4")
    assert r.returncode == 0, r.stderr[-2000:]
    r = run(tmp, "vip.report", "tracking.experiment=smoke")  # the smoke sweep's own experiment
    assert r.returncode == 0, r.stderr[-2000:]
    mlflow.set_tracking_uri(f"sqlite:///{tmp}/outputs/mlflow.db")
    return tmp


def recomputed(tmp):
    client = mlflow.MlflowClient()
    runs = mlflow.search_runs(experiment_names=["smoke"], filter_string="tags.`vip.kind` = 'cell'")
    out = {}
    for _, r in runs.iterrows():
        path = client.download_artifacts(r["run_id"], "trials.parquet", str(tmp / r["run_id"]))
        out[(r["tags.vip.assistant"], int(r["tags.vip.seed"]))] = metrics.per_trial(pd.read_parquet(path))
    return out


def test_tables_match_the_trial_logs(store):
    logs = recomputed(store)
    solo = pd.concat([v for (a, _), v in sorted(logs.items()) if a == "none"])
    helped = pd.concat([v for (a, _), v in sorted(logs.items()) if a == "pd"])
    t1 = pd.read_csv(store / "outputs/reports/table1_solo_pilots.csv", index_col="pilot")
    assert t1.loc["pd", "Crashes"] == solo["crashes"].sum()
    assert t1.loc["pd", "μ|θ| (°)"] == pytest.approx(solo["mean_abs_theta_deg"].mean())
    assert t1.loc["pd", "RMS ω (°/s)"] == pytest.approx(solo["rms_omega_deg_s"].mean())
    t3 = pd.read_csv(store / "outputs/reports/table3_long.csv").set_index(["assistant", "metric"])
    assert t3.loc[("pd", "crashes"), "diff"] == helped["crashes"].sum() - solo["crashes"].sum()
    assert t3.loc[("pd", "pct_destab"), "diff"] == pytest.approx(helped["pct_destab"].mean() - solo["pct_destab"].mean())
    assert t3.loc[("pd", "crashes"), "n"] == 9


def test_cell_runs_carry_their_differences(store):
    runs = mlflow.search_runs(experiment_names=["smoke"], filter_string="tags.`vip.assistant` = 'pd'")
    assert len(runs) == 3 and runs["metrics.diff_crashes"].notna().all()
    # readable without extra columns: named <pilot>/<assistant>, rule, seed and trial count as tags
    assert set(runs["tags.mlflow.runName"]) == {"pd/pd"} and set(runs["tags.vip.seed"]) == {"0", "1", "2"}
    assert set(runs["tags.vip.rule"]) == {"ref 60 fps"} and set(runs["tags.vip.n_trials"]) == {"3"}
    logs = recomputed(store)
    for _, r in runs.iterrows():
        seed = int(r["tags.vip.seed"])
        expect = logs[("pd", seed)]["crashes"].sum() - logs[("none", seed)]["crashes"].sum()
        assert r["metrics.diff_crashes"] == expect


def test_report_writes_every_table_and_figure(store):
    out = store / "outputs/reports"
    for name in ("table1_solo_pilots", "table3_assisted_minus_solo", "ranking"):
        for ext in (".md", ".csv", ".tex"):
            assert (out / f"{name}{ext}").stat().st_size > 0
    agreement = (out / "paper_agreement.md").read_text()
    assert "n = 9 trials per cell" in agreement and "not run: 17" in agreement     # the store has no paper cell
    assert pd.read_csv(out / "paper_agreement.csv").query("metric == 'all' and assistant == 'all'")["n_cells"].item() == 0
    assert "hold 3 trials each, no more than the paper's 3" in (out / "table3_by_n.md").read_text()
    assert not (out / "table3_by_n.csv").exists()
    for fig in ("table3_heatmap.png", "table3_crash_forest.png", "phase_pd_solo.png", "phase_pd_pd.png",
                "deflection_probabilities.png"):
        assert (out / fig).stat().st_size > 1000
    for ext in (".md", ".csv", ".tex"):
        assert (out / f"table3_paper_layout{ext}").stat().st_size > 0
    reports = mlflow.search_runs(experiment_names=["reports"], filter_string="tags.`vip.kind` = 'report'")
    assert len(reports) == 1 and reports["tags.mlflow.runName"].item() == "report smoke"
    assert reports["tags.vip.source_experiment"].item() == "smoke"
    # the experiment it read holds its cells and their sweep only
    kinds = mlflow.search_runs(experiment_names=["smoke"])["tags.vip.kind"]
    assert set(kinds) == {"cell", "sweep"}


def test_every_markdown_table_the_report_writes_is_well_formed(store):
    mds = sorted((store / "outputs/reports").rglob("*.md"))
    assert len(mds) >= 6
    problems = [p for md in mds for p in markdown_table_problems(md.read_text(), md.name)]
    assert problems == []
    header = (store / "outputs/reports/table1_solo_pilots.md").read_text().splitlines()[2]
    assert r"| μ\|θ\| (°) |" in header  # a '|' of a label is escaped, so the label stays one cell


def test_every_latex_table_the_report_writes_is_ascii_and_compiles(store, tmp_path):
    texs = sorted((store / "outputs/reports").rglob("*.tex"))
    assert {t.stem for t in texs} >= {"table1_solo_pilots", "table3_assisted_minus_solo", "table3_paper_layout",
                                      "ranking"}
    for t in texs:
        assert t.read_text().isascii(), t.name  # every symbol mapped by vip.tables.tex_escape
    assert r"$\mu{}|{}\theta{}|$ ($^{\circ}$)" in (store / "outputs/reports/table1_solo_pilots.tex").read_text()
    compile_tex(texs, tmp_path)


def test_every_figure_the_report_writes_is_paper_ready(store):
    pngs = sorted((store / "outputs/reports").rglob("*.png"))
    assert len(pngs) >= 5
    assert [p for png in pngs for p in figures.problems(png)] == []


def test_kill_and_rerun_leaves_one_finished_run_per_cell(tmp_path):
    args = [sys.executable, "-m", "vip.run", "-m", "pilot=pd", "assistant=none,pd", "trial.seed=0,1,2",
            "trial.duration_s=4", "hydra.launcher.n_jobs=1"]
    p = subprocess.Popen(args, cwd=tmp_path, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                         text=True, start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline:  # wait until at least one cell finished, then kill -9 everything
        line = p.stdout.readline()
        if "[vip]" in line:
            break
    os.killpg(p.pid, signal.SIGKILL)
    p.wait()
    r = subprocess.run(args, cwd=tmp_path, env=ENV, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path}/outputs/mlflow.db")
    runs = mlflow.search_runs(experiment_names=["vip"], filter_string="tags.`vip.kind` = 'cell'")
    finished = runs[runs["status"] == "FINISHED"]
    assert finished["tags.vip.resume_key"].nunique() == 6
    assert len(finished) == 6
    assert r.stdout.count("skipped") >= 1


def test_compare_to_writes_the_sign_agreement_with_another_report(store, tmp_path):
    other = tmp_path / "other"
    other.mkdir()
    t3 = pd.read_csv(store / "outputs/reports/table3_long.csv")
    flip = t3.index[(t3["metric"] == "crashes") & (t3["diff"] != 0)][:1]
    t3.loc[flip, "diff"] *= -1    # one crash cell of the other report has the opposite sign
    t3.to_csv(other / "table3_long.csv", index=False)
    out = tmp_path / "cmp"
    r = run(store, "vip.report", "tracking.experiment=smoke", f"compare_to={other}", f"out_dir={out}")
    assert r.returncode == 0, r.stderr[-2000:]
    s = pd.read_csv(out / "profile_agreement.csv").set_index("metric")
    assert s.loc["all", "cells"] == len(t3) and s.loc["all", "agree"] == len(t3) - len(flip)
    assert "| crashes |" in (out / "profile_agreement.md").read_text()


def test_compare_to_a_folder_without_a_report_is_one_line(store, tmp_path):
    r = run(store, "vip.report", "tracking.experiment=smoke", f"compare_to={tmp_path}", f"out_dir={tmp_path / 'x'}")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "compare_to=" in r.stderr and "table3_long.csv" in r.stderr
    assert not (tmp_path / "x").exists()


def test_an_out_dir_that_cannot_be_created_is_one_line(store, tmp_path):
    (tmp_path / "a_file").write_text("")
    r = run(store, "vip.report", "tracking.experiment=smoke", f"out_dir={tmp_path / 'a_file' / 'reports'}")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert r.stderr.startswith("vip.report: error: out_dir=") and "the folder cannot be created" in r.stderr


def test_a_store_without_cells_leaves_no_report_folder(tmp_path):
    r = run(tmp_path, "vip.report", f"out_dir={tmp_path / 'reports'}")
    assert r.returncode != 0 and "holds no FINISHED cell runs" in r.stderr
    assert not (tmp_path / "reports").exists()


def test_a_retrained_assistant_supersedes_its_older_cells(tmp_path):
    """Cells of a retrained model (new resume keys, same pilot × assistant × rule) replace the old
    ones in the report instead of standing beside them."""
    from vip.report import cell_runs

    mlflow.set_tracking_uri(f"sqlite:///{tmp_path}/mlflow.db")
    exp = mlflow.create_experiment("grid")
    ids = {}
    for key, assistant, pilot in [("old", "sac_airl", "good_mars"), ("solo", "none", "good_mars"),
                                  ("new", "sac_airl", "good_mars"), ("other", "sac_airl", "bad_mars")]:
        with mlflow.start_run(experiment_id=exp) as r:
            mlflow.set_tags({"vip.kind": "cell", "vip.resume_key": key, "vip.pilot": pilot,
                             "vip.assistant": assistant, "vip.seed": "0"})
            mlflow.log_params({"trial.follow": "ref", "trial.reaction_delay_s": 0.4,
                               "trial.ref_frame_rate_hz": 60.0, "trial.acceptance_prob": 0.8})
        ids[key] = r.info.run_id
        time.sleep(0.01)  # distinct start times
    cells = cell_runs("grid")
    assert sorted(cells["run_id"]) == sorted([ids["solo"], ids["new"], ids["other"]])
