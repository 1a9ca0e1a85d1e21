"""Launchers are config only: joblib and submitit_local give the same numbers; SLURM's sbatch script.

The same 4-cell sweep (PD pilot, assistant none/pd, seeds 0/1, 5-s trials) runs with the default
joblib launcher and with `hydra/launcher=local` (submitit's local executor: one process per job).
"""
import os
import re
import subprocess
from pathlib import Path

import pandas as pd
from mlflow.tracking import MlflowClient

from tests.sweeps import sweep as run_sweep

CONF_DIR = str(Path(__file__).resolve().parent.parent / "conf")
SWEEP = ["-m", "experiment=smoke", "trial.seed=0,1", "trial.duration_s=5",
         "tracking.log_plots=false", "tracking.log_trials=false"]
SUBMITIT = ["hydra/launcher=local"]


def sweep(cwd: Path, *extra: str) -> subprocess.CompletedProcess:
    return run_sweep(cwd, *SWEEP, *extra)


def per_trial_by_key(cwd: Path) -> dict[str, pd.DataFrame]:
    """{resume key: per_trial_metrics.csv} for every FINISHED cell run of the sweep in `cwd`."""
    client = MlflowClient(f"sqlite:///{cwd}/outputs/mlflow.db")
    exp = client.get_experiment_by_name("smoke")  # experiment=smoke's own experiment
    runs = client.search_runs([exp.experiment_id], filter_string="tags.`vip.kind` = 'cell'")
    assert {r.info.status for r in runs} == {"FINISHED"}
    parent = {r.data.tags.get("mlflow.parentRunId") for r in runs}
    assert len(parent) == 1 and None not in parent  # the env-var hand-off reached every job
    out = {}
    for r in runs:
        path = client.download_artifacts(r.info.run_id, "per_trial_metrics.csv", str(cwd / r.info.run_id))
        out[r.data.tags["vip.resume_key"]] = pd.read_csv(path)
    return out


def test_joblib_and_submitit_local_give_identical_per_trial_metrics(tmp_path):
    sweep(tmp_path / "joblib")
    sweep(tmp_path / "submitit", *SUBMITIT)
    a, b = per_trial_by_key(tmp_path / "joblib"), per_trial_by_key(tmp_path / "submitit")
    assert len(a) == 4 and set(a) == set(b)
    for key in a:
        pd.testing.assert_frame_equal(a[key], b[key], check_exact=True)

    # submitit_local ran every job as its own process: one job folder per job, named by its PID
    folders = [p for p in (tmp_path / "submitit" / "outputs" / "multirun").glob("*/*/.submitit/*")
               if p.name.isdigit()]
    pids = {int(p.name) for p in folders}
    assert len(folders) == 4 and len(pids) == 4 and os.getpid() not in pids
    for p in folders:
        log = (p / f"{p.name}_0_log.out").read_text()
        assert re.search(rf"JobEnvironment\(job_id={p.name},", log), log[-1000:]
        assert "Job completed successfully" in log


def test_slurm_config_renders_an_sbatch_job_array(tmp_path, monkeypatch):
    """No cluster here: check that every key of conf/hydra/launcher/slurm.yaml is accepted by
    submitit and lands in the sbatch script it would submit (as Hydra's SlurmLauncher does)."""
    import submitit
    from hydra import compose, initialize_config_dir
    from hydra_plugins.hydra_submitit_launcher.config import BaseQueueConf
    from omegaconf import OmegaConf

    fake_bin = tmp_path / "bin"
    fake_bin.mkdir()
    (fake_bin / "srun").write_text("#!/bin/sh\nexit 1\n")  # submitit only checks that srun exists
    (fake_bin / "srun").chmod(0o755)
    monkeypatch.setenv("PATH", f"{fake_bin}{os.pathsep}{os.environ['PATH']}")

    overrides = ["hydra/launcher=slurm", "hydra.launcher.partition=cpu",
                 "hydra.launcher.timeout_min=30", "hydra.launcher.array_parallelism=2"]
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=overrides, return_hydra_config=True)
    params = OmegaConf.to_container(cfg.hydra.launcher, resolve=False)
    assert params.pop("_target_").endswith("SlurmLauncher")
    for key in ("submitit_folder", "name"):  # interpolations resolved by Hydra at launch time
        params.pop(key)
    ex = submitit.AutoExecutor(cluster="slurm", folder=str(tmp_path / "sub"),
                               slurm_max_num_timeout=params.pop("max_num_timeout"))
    base = set(OmegaConf.structured(BaseQueueConf).keys())
    ex.update_parameters(**{k if k in base else f"slurm_{k}": v for k, v in params.items()})
    ex._executor.parameters["map_count"] = 4  # a 4-cell sweep becomes one array
    script = ex._executor._make_submission_file_text("python -m vip.run", "uid")
    for line in ("#SBATCH --partition=cpu", "#SBATCH --time=30", "#SBATCH --array=0-3%2",
                 "#SBATCH --cpus-per-task=1", "#SBATCH --mem=4GB", "export MLFLOW_DISABLE_TELEMETRY=true"):
        assert line in script, script



GROUP_SWEEP = ["-m", "pilot=pd", "assistants=[none,pd]", "trial.seed=0,1", "trial.duration_s=1", "trial.n_trials=2",
               "tracking.log_plots=false", "tracking.log_trials=false"]


def _clean_env(monkeypatch, tmp_path):
    from vip import composed_cells, tracking

    monkeypatch.chdir(tmp_path)
    for name in (tracking.PARENT_ENV, tracking.SWEEP_ENV, tracking.SWEEP_FILE_ENV, composed_cells.ENV):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setattr("sys.argv", ["vip.run"])


def test_the_workers_started_during_the_checks_run_the_sweep_and_see_what_the_parent_wrote_later(
        tmp_path, monkeypatch):
    """vip.warm_workers: Hydra's joblib launcher reuses the executor the warm-up started (every
    cell's owner is a warmed process), and those workers, started before the parent run and the
    preflight's cells existed, still nest their cells under the sweep and take its cells."""
    from vip import composed_cells, run, tracking, warm_workers

    _clean_env(monkeypatch, tmp_path)
    warmed: list[int] = []
    wait = warm_workers.Warm.wait
    monkeypatch.setattr(warm_workers.Warm, "wait", lambda self: warmed.extend(wait(self)) or self.pids)
    keep = composed_cells.keep

    def marked(overrides, cfg):  # the preflight's configs, told apart from a job's own compose
        keep(overrides, {**cfg, "trial": {**cfg["trial"], "duration_s": 1.5}})

    monkeypatch.setattr(composed_cells, "keep", marked)
    run.main([*GROUP_SWEEP, f"hydra.sweep.dir={tmp_path}/multirun"])
    assert len(warmed) == 2
    client = MlflowClient(f"sqlite:///{tmp_path}/outputs/mlflow.db")
    exp = client.get_experiment_by_name("vip")
    sweep, = client.search_runs([exp.experiment_id], filter_string="tags.`vip.kind` = 'sweep'")
    cells = client.search_runs([exp.experiment_id], filter_string="tags.`vip.kind` = 'cell'")
    assert len(cells) == 4 and {r.info.status for r in cells} == {"FINISHED"}
    assert {int(r.data.tags["vip.owner"].split("/")[1]) for r in cells} <= set(warmed)
    assert {r.data.tags.get("mlflow.parentRunId") for r in cells} == {sweep.info.run_id}
    assert {r.data.tags["vip.sweep_id"] for r in cells} == {"multirun"}
    assert sweep.data.tags["vip.children_finished"] == "4"
    assert {r.data.params["trial.duration_s"] for r in cells} == {"1.5"}  # the preflight's configs
    assert not composed_cells._folder and tracking.SWEEP_FILE_ENV not in os.environ  # nothing left


def test_a_sweep_whose_checks_fail_ends_the_workers_it_started(tmp_path, monkeypatch, capsys):
    import time

    import pytest
    from joblib.externals.loky import reusable_executor

    from vip import composed_cells, run, warm_workers

    _clean_env(monkeypatch, tmp_path)
    processes = []
    start = warm_workers.start

    def recording(*args):
        handle = start(*args)
        processes.extend(reusable_executor._executor._processes.values())
        return handle

    monkeypatch.setattr(warm_workers, "start", recording)
    with pytest.raises(SystemExit) as e:  # the first job composes (the warm-up starts), the second is invalid
        run.main(["-m", "experiment=smoke", "trial.acceptance_prob=0.5,1.5", f"hydra.sweep.dir={tmp_path}/multirun"])
    assert e.value.code == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        "vip.run: error: trial.acceptance_prob=1.5 is invalid: expected a probability in [0, 1]"]
    assert len(processes) == 2
    deadline = time.monotonic() + 30
    while any(p.is_alive() for p in processes) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(p.is_alive() for p in processes)
    assert not composed_cells._folder and not (tmp_path / "outputs").exists()


def test_after_a_cancel_an_error_of_lokys_manager_thread_is_not_printed(tmp_path):
    """A cancelled warm-up (the checks failed) can leave loky's manager thread raising a KeyError
    for a withdrawn task while the command ends; that traceback would follow the one-line error.
    Real workers, cancelled; then an exception in a thread of the manager's name is not printed
    and one in any other thread still is."""
    import sys
    import textwrap

    script = textwrap.dedent("""
        import threading
        from vip import warm_workers

        handle = warm_workers.Warm({"n_jobs": 2, "backend": "loky"}, 2, ("json",))
        handle.cancel()

        def fail(message):
            raise RuntimeError(message)

        for name, message in ((warm_workers.LOKY_MANAGER_THREAD, "from the manager"), ("other", "from another")):
            t = threading.Thread(target=fail, args=(message,), name=name)
            t.start()
            t.join()
    """)
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "from the manager" not in r.stderr
    assert "Exception in thread other" in r.stderr and "RuntimeError: from another" in r.stderr
