"""`python -m vip.run` end to end in a scratch directory with a real MLflow sqlite store."""
import os
import subprocess
import sys

import mlflow
import pandas as pd
import pytest

ENV = {**os.environ, "MLFLOW_DISABLE_TELEMETRY": "true", "HYDRA_FULL_ERROR": "0"}


def vip_run(tmp_path, *args):
    return subprocess.run([sys.executable, "-m", "vip.run", *args], cwd=tmp_path, env=ENV,
                          capture_output=True, text=True, timeout=300)


def cell_runs(tmp_path):
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path}/outputs/mlflow.db")
    runs = mlflow.search_runs(experiment_names=["vip"])
    return runs, runs[runs["tags.vip.kind"] == "cell"]


@pytest.mark.parametrize("arg, expected", [
    ("trial.acceptance_prob=1.5", "trial.acceptance_prob=1.5 is invalid: expected a probability in [0, 1]"),
    ("trial.reaction_delay_s=-1", "trial.reaction_delay_s=-1.0 is invalid: expected a delay ≥ 0 s"),
    ("trial.acceptanc_prob=0.8", "trial.acceptanc_prob is not a known key"),
    ("assistant=nonexistent", "Could not find 'assistant/nonexistent'"),
    ("physics.k_gravity=1", "physics.k_gravity is not a known key"),
])
def test_bad_input_gives_one_line_and_no_run(tmp_path, arg, expected):
    r = vip_run(tmp_path, "-m", "assistant=none,pd", arg)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("vip.run: error: ") and expected in lines[0]
    assert not (tmp_path / "outputs").exists()  # nothing started, nothing half-written


def test_sweep_six_cells_two_workers_then_one_worker_identical(tmp_path):
    args = ["-m", "pilot=pd", "assistant=none,pd", "trial.seed=0,1,2", "trial.duration_s=5"]
    r = vip_run(tmp_path, *args)
    assert r.returncode == 0, r.stderr[-2000:]
    runs, cells = cell_runs(tmp_path)
    parents = runs[runs["tags.vip.kind"] == "sweep"]
    assert len(parents) == 1 and len(cells) == 6
    assert set(cells["status"]) == {"FINISHED"}
    assert set(cells["tags.mlflow.parentRunId"]) == {parents["run_id"].iloc[0]}
    assert set(cells["tags.mlflow.runName"]) == {"pd/none", "pd/pd"}

    # a rerun skips finished cells (same resume key) ...
    r = vip_run(tmp_path, *args)
    assert r.returncode == 0 and r.stdout.count("skipped") == 6
    assert len(cell_runs(tmp_path)[1]) == 6
    # ... and force=true with one worker reproduces every per-trial number
    r = vip_run(tmp_path, *args, "force=true", "hydra.launcher.n_jobs=1")
    assert r.returncode == 0, r.stderr[-2000:]
    _, cells = cell_runs(tmp_path)
    assert len(cells) == 12
    client = mlflow.MlflowClient()
    per_trial = {}
    for _, row in cells.iterrows():
        path = client.download_artifacts(row["run_id"], "per_trial_metrics.csv", str(tmp_path / row["run_id"]))
        per_trial.setdefault(row["tags.vip.resume_key"], []).append(pd.read_csv(path))
    assert len(per_trial) == 6
    for frames in per_trial.values():
        assert len(frames) == 2
        pd.testing.assert_frame_equal(frames[0], frames[1])


def test_failing_cell_is_recorded_failed_and_the_sweep_goes_on(tmp_path):
    r = vip_run(tmp_path, "-m", "pilot.kp=0.6,not-a-number", "trial.duration_s=1", "trial.n_trials=1")
    assert r.returncode == 1
    assert "1 of 2 jobs FAILED" in r.stderr
    _, cells = cell_runs(tmp_path)
    assert sorted(cells["status"]) == ["FAILED", "FINISHED"]
    failed = cells[cells["status"] == "FAILED"].iloc[0]
    assert "TypeError" in failed["tags.vip.error"] or "ufunc" in failed["tags.vip.error"]
