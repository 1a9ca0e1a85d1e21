"""Runs of a killed process are ended (KILLED, `vip.error = interrupted`) when the next sweep or
run starts; runs of live processes are not. Real processes, a real sqlite store."""
import os
import signal
import socket
import sqlite3
import subprocess
import sys
import time

import mlflow
import pytest

from vip import tracking
from vip.mlflow_names import Tag

ENV = {**os.environ, "MLFLOW_DISABLE_TELEMETRY": "true", "HYDRA_FULL_ERROR": "0", "PYTHONUNBUFFERED": "1"}


def vip_run(cwd, *args):
    return subprocess.run([sys.executable, "-m", "vip.run", *args], cwd=cwd, env=ENV, capture_output=True,
                          text=True, timeout=600)


def store_args(tmp_path) -> list[str]:
    return [f"tracking.uri=sqlite:///{tmp_path}/store/mlflow.db", f"tracking.artifact_root={tmp_path}/store/artifacts",
            "tracking.log_trials=false", "tracking.log_plots=false"]


def cell_statuses(db) -> dict[str, int]:
    """Cell runs per status, read straight from the sqlite file while another process writes it."""
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=1) as con:
            rows = con.execute("SELECT r.status, count(*) FROM runs r JOIN tags t ON t.run_uuid = r.run_uuid "
                               "WHERE t.key = 'vip.kind' AND t.value = 'cell' GROUP BY r.status").fetchall()
    except sqlite3.Error:  # not created yet, or its tables not yet
        return {}
    return dict(rows)


def start_and_kill(tmp_path, args, ready) -> None:
    """Start `python -m vip.run *args` in its own process group and SIGKILL the group as soon as
    `ready(cell statuses)` holds (polling the store)."""
    db = tmp_path / "store" / "mlflow.db"
    with open(tmp_path / "killed.log", "w") as log:
        proc = subprocess.Popen([sys.executable, "-m", "vip.run", *args], cwd=tmp_path, stdout=log,
                                stderr=subprocess.STDOUT, env=ENV, start_new_session=True)
        try:
            while not ready(cell_statuses(db)):
                assert proc.poll() is None, (tmp_path / "killed.log").read_text()[-3000:]
                time.sleep(0.05)
        finally:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def runs(tmp_path):
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path}/store/mlflow.db")
    return mlflow.search_runs(experiment_names=["vip"])


def test_an_owner_is_alive_while_its_process_runs():
    assert tracking.owner_alive(tracking.owner()) is True
    child = subprocess.Popen(["sleep", "30"])
    stat = tracking._proc_stat(child.pid)
    tag = f"{socket.gethostname()}/{child.pid}/{tracking._boot_id()}:{stat[1]}"
    assert tracking.owner_alive(tag) is True
    assert tracking.owner_alive(tag + "0") is False  # the same pid, another start: another process
    child.kill()
    while tracking._proc_stat(child.pid)[0] != "Z":  # killed, not yet reaped
        time.sleep(0.01)
    assert tracking.owner_alive(tag) is False
    child.wait()
    assert tracking.owner_alive(tag) is False
    assert tracking.owner_alive("another-host/1/x") is None  # not knowable here: left alone
    assert tracking.owner_alive(None) is False  # a run from before owners were recorded


def test_only_runs_of_dead_owners_are_ended(tmp_path):
    exp = tracking.prepare_store({"uri": f"sqlite:///{tmp_path}/mlflow.db", "experiment": "vip"})
    client = mlflow.MlflowClient()
    gone = subprocess.Popen(["true"])
    gone.wait()
    owners = {"live": tracking.owner(), "gone": f"{socket.gethostname()}/{gone.pid}/",
              "remote": "another-host/4242/x", "legacy": None}
    ids = {}
    for name, owner in owners.items():
        for kind in ("cell", "sweep", "report"):
            tags = {"vip.kind": kind, **({Tag.OWNER: owner} if owner else {})}
            ids[name, kind] = client.create_run(exp, run_name=f"{name}-{kind}", tags=tags).info.run_id
    try:
        ended = tracking.end_interrupted(exp)
        assert len(ended) == 4
        for (name, kind), run_id in ids.items():
            run = client.get_run(run_id)
            stale = name in ("gone", "legacy") and kind != "report"  # only runs this package ends itself
            assert run.info.status == ("KILLED" if stale else "RUNNING"), (name, kind)
            assert run.data.tags.get("vip.error") == ("interrupted" if stale else None)
    finally:
        mlflow.set_tracking_uri("")


def test_a_killed_run_is_ended_when_the_next_run_starts(tmp_path):
    cell = ["pilot=pd", "assistant=pd", "trial.n_trials=1", *store_args(tmp_path)]
    start_and_kill(tmp_path, [*cell, "trial.duration_s=600"], lambda s: s.get("RUNNING", 0) >= 1)
    before = runs(tmp_path)
    assert before["status"].tolist() == ["RUNNING"]

    r = vip_run(tmp_path, *cell, "trial.duration_s=1")  # another cell: its start ends the stale one
    assert r.returncode == 0, r.stderr[-2000:]
    assert "1 interrupted runs (their processes are gone) ended as KILLED: pd/pd seed=0" in r.stdout
    after = runs(tmp_path).set_index("run_id")
    killed = after.loc[before["run_id"].iloc[0]]
    assert (killed["status"], killed["tags.vip.error"]) == ("KILLED", "interrupted")
    assert sorted(after["status"]) == ["FINISHED", "KILLED"]


@pytest.mark.slow
def test_a_killed_sweep_is_ended_and_completed_by_its_rerun(tmp_path):
    args = ["-m", "pilot=pd", "assistant=none,pd", "trial.seed=0,1,2", "trial.duration_s=120", "trial.n_trials=1",
            *store_args(tmp_path)]
    # the whole process group (launcher and workers), while a cell is simulated and another is done
    start_and_kill(tmp_path, args, lambda s: s.get("FINISHED", 0) >= 1 and s.get("RUNNING", 0) >= 1)
    before = runs(tmp_path)
    assert set(before.loc[before["tags.vip.kind"] == "sweep", "status"]) == {"RUNNING"}
    cells = before[before["tags.vip.kind"] == "cell"]
    interrupted = set(cells.loc[cells["status"] == "RUNNING", "run_id"])
    finished = set(cells.loc[cells["status"] == "FINISHED", "run_id"])
    assert interrupted and finished and len(finished) < 6  # provably killed mid-sweep

    r = vip_run(tmp_path, *args)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "interrupted runs (their processes are gone) ended as KILLED" in r.stdout
    after = runs(tmp_path)
    assert "RUNNING" not in set(after["status"])
    killed = after[after["status"] == "KILLED"]
    old_parent = before.loc[before["tags.vip.kind"] == "sweep", "run_id"].iloc[0]
    assert set(killed["run_id"]) == interrupted | {old_parent}
    assert set(killed["tags.vip.error"]) == {"interrupted"}
    done = after[(after["tags.vip.kind"] == "cell") & (after["status"] == "FINISHED")]
    assert len(done) == 6 and done["tags.vip.resume_key"].nunique() == 6  # exactly one per cell
    assert finished <= set(done["run_id"]) and r.stdout.count("skipped") == len(finished)
    new_parent = after.loc[(after["tags.vip.kind"] == "sweep") & (after["status"] == "FINISHED"), "run_id"]
    rerun = done[~done["run_id"].isin(finished)]
    assert len(rerun) == 6 - len(finished)  # the missing cells, simulated by the rerun's sweep
    assert set(rerun["tags.mlflow.parentRunId"]) == {new_parent.iloc[0]}
