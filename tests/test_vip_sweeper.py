"""vip's sweeper (hydra_plugins/vip_sweeper): the basic sweeper's jobs, the last cell group split
by assistant when `hydra.sweeper.split_last` says so, with the same cells and the same numbers."""
import subprocess
import sys
from pathlib import Path

import pandas as pd
from mlflow.tracking import MlflowClient

from hydra_plugins.vip_sweeper.vip_sweeper import split_job
from tests.sweeps import ENV
from tests.sweeps import sweep as run_sweep
# 3 rules × (solo, PD assistant), PD pilot: 3 cell groups of 2 cells; numpy policies only
SWEEP = ["-m", "pilot=pd", "response=immediate,lagged_0.1,ref_60", "assistants=[none,pd]",
         "trial.duration_s=4", "tracking.log_plots=false", "tracking.log_trials=false"]


def test_a_job_is_split_by_dealing_its_assistants_in_turn():
    job = ["response=ref_60", "assistants=[a,b,c,d,e,f,g,h,i]", "trial.n_trials=10"]
    a = list("abcdefghi")
    assert split_job(job, a, 2) == [["response=ref_60", "trial.n_trials=10", "assistants=[a,c,e,g,i]"],
                                    ["response=ref_60", "trial.n_trials=10", "assistants=[b,d,f,h]"]]
    assert [p[-1] for p in split_job(["x=1"], a, 4)] == [
        "assistants=[a,e,i]", "assistants=[b,f]", "assistants=[c,g]", "assistants=[d,h]"]
    assert split_job(job, a, 1) == [job]
    assert split_job(job, ["a"], 2) == [job]  # fewer assistants than parts: left whole
    assert split_job(["pilot=pd"], [], 2) == [["pilot=pd"]]  # not a cell group


def sweep(cwd: Path, *extra: str) -> subprocess.CompletedProcess:
    return run_sweep(cwd, *SWEEP, *extra)


def cells(cwd: Path) -> dict[str, tuple[str, pd.DataFrame]]:
    """{resume key: (cell group id, per-trial metrics)} of the sweep's FINISHED cell runs."""
    client = MlflowClient(f"sqlite:///{cwd}/outputs/mlflow.db")
    runs = client.search_runs([client.get_experiment_by_name("vip").experiment_id],
                              filter_string="tags.`vip.kind` = 'cell'")
    assert {r.info.status for r in runs} == {"FINISHED"}
    out = {}
    for r in runs:
        path = client.download_artifacts(r.info.run_id, "per_trial_metrics.csv", str(cwd / r.info.run_id))
        out[r.data.tags["vip.resume_key"]] = (r.data.tags["vip.cell_group"], pd.read_csv(path))
    return out


def test_the_last_cell_group_split_in_two_gives_the_same_cells_and_numbers(tmp_path):
    whole = sweep(tmp_path / "whole")
    split = sweep(tmp_path / "split", "hydra.sweeper.split_last=2")
    assert "launching 3 jobs" in whole.stdout + whole.stderr
    assert "launching 4 jobs" in split.stdout + split.stderr
    a, b = cells(tmp_path / "whole"), cells(tmp_path / "split")
    assert len(a) == 6 and set(a) == set(b)
    for key in a:
        pd.testing.assert_frame_equal(a[key][1], b[key][1], check_exact=True)
    assert len({g for g, _ in a.values()}) == 3
    assert len({g for g, _ in b.values()}) == 4  # the last rule's solo and PD cells: a group each


def test_a_bad_split_is_one_line_and_exit_2(tmp_path):
    r = subprocess.run([sys.executable, "-m", "vip.run", *SWEEP, "hydra.sweeper.split_last=0"], cwd=tmp_path,
                       env=ENV, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.strip() == "vip.run: error: hydra.sweeper.split_last=0 is invalid: expected a whole number ≥ 1"
    assert not (tmp_path / "outputs" / "mlflow.db").exists()
