"""`python -m vip.run` end to end in a scratch directory with a real MLflow sqlite store."""
import os
import subprocess
import sys

import mlflow
import numpy as np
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
    ("trial.follow=late", "trial.follow='late' is invalid: expected one of lagged, onset, ref"),
    ("trial.assistant_evaluate=some", "trial.assistant_evaluate='some' is invalid: expected one of usable, gated, always"),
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


def test_two_of_hydras_modes_are_one_line_and_exit_2(tmp_path):
    r = vip_run(tmp_path, "-m", "assistant=none,pd", "--cfg", "job")
    assert r.returncode == 2
    assert r.stderr.strip() == ("vip.run: error: --multirun and --cfg cannot be given together: Hydra runs only "
                                "one of --run, --multirun, --cfg, --info and --shell-completion")
    assert not (tmp_path / "outputs").exists()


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


@pytest.mark.parametrize("order", [("none", "pd"), ("pd", "none")])
def test_single_runs_get_their_differences_in_either_order(tmp_path, order):
    """Outside a sweep (no sweep end to fill gaps): an assisted run logged after its solo baseline
    gets its differences as it is logged; one logged before gets them from the solo's run."""
    for assistant in order:
        r = vip_run(tmp_path, "pilot=pd", f"assistant={assistant}", "trial.duration_s=3", "trial.n_trials=2")
        assert r.returncode == 0, r.stderr[-2000:]
    _, cells = cell_runs(tmp_path)
    solo = cells[cells["tags.vip.assistant"] == "none"]["run_id"].item()
    helped = cells[cells["tags.vip.assistant"] == "pd"].iloc[0]
    assert helped["tags.vip.diffs_solo_run"] == solo and np.isfinite(helped["metrics.diff_crashes"])


def test_per_trial_values_as_metrics_only_when_asked(tmp_path):
    for flag in ("true", "false"):
        r = vip_run(tmp_path, "pilot=pd", "assistant=none", f"trial.seed={int(flag == 'true')}", "trial.duration_s=2",
                    "trial.n_trials=2", f"tracking.log_trial_metrics={flag}")
        assert r.returncode == 0, r.stderr[-2000:]
    cells = cell_runs(tmp_path)[1]
    client = mlflow.MlflowClient()
    for _, row in cells.iterrows():
        metrics = client.get_run(row["run_id"]).data.metrics
        assert ("trial_crashes" in metrics) == (row["params.tracking.log_trial_metrics"] == "True")
        assert "crashes" in metrics and len(pd.read_csv(client.download_artifacts(
            row["run_id"], "per_trial_metrics.csv", str(tmp_path / row["run_id"])))) == 2


def test_failing_cell_is_recorded_failed_and_the_sweep_goes_on(tmp_path):
    r = vip_run(tmp_path, "-m", "pilot.kp=0.6,not-a-number", "trial.duration_s=1", "trial.n_trials=1")
    assert r.returncode == 1
    assert "1 of 2 jobs FAILED" in r.stderr
    _, cells = cell_runs(tmp_path)
    assert sorted(cells["status"]) == ["FAILED", "FINISHED"]
    failed = cells[cells["status"] == "FAILED"].iloc[0]
    assert "TypeError" in failed["tags.vip.error"] or "ufunc" in failed["tags.vip.error"]


GROUP = ["pilot=pd,human_good", "trial.duration_s=3", "trial.n_trials=2"]


def test_cell_group_logs_one_run_per_cell_equal_to_single_cells_and_a_rerun_skips(tmp_path, monkeypatch):
    r = vip_run(tmp_path, "-m", *GROUP, "assistants=[none,pd]")
    assert r.returncode == 0, r.stderr[-2000:]
    runs, cells = cell_runs(tmp_path)
    assert len(runs[runs["tags.vip.kind"] == "sweep"]) == 1 and len(cells) == 4
    assert set(cells["status"]) == {"FINISHED"}
    assert sorted(cells["tags.mlflow.runName"]) == ["human_good/none", "human_good/pd", "pd/none", "pd/pd"]
    for _, row in cells.iterrows():
        pilot, assistant = row["tags.mlflow.runName"].split("/")
        assert (row["tags.vip.pilot"], row["tags.vip.assistant"], row["params.assistant.name"]) == (
            pilot, assistant, assistant)
        assert row["tags.vip.kind"] == "cell" and row["metrics.group_cells"] == 2
        assert row["metrics.time_simulate_s"] == pytest.approx(row["metrics.group_time_simulate_s"] / 2)
    # one cell group per pilot: its two cells share the group tag and the solo baseline
    assert cells.groupby("tags.vip.pilot")["tags.vip.cell_group"].nunique().tolist() == [1, 1]
    assert cells["tags.vip.cell_group"].nunique() == 2
    assisted = cells[cells["tags.vip.assistant"] == "pd"]
    solo = cells[cells["tags.vip.assistant"] == "none"].set_index("tags.vip.pilot")["run_id"]
    assert (assisted["tags.vip.diffs_solo_run"].to_numpy() == solo[assisted["tags.vip.pilot"]].to_numpy()).all()
    assert assisted["metrics.diff_crashes"].notna().all()
    # logged with the cell, from the frames in memory: exactly what `fill_differences` computes
    # from the stored per-trial files
    from vip.baseline import difference_metrics, read_per_trial

    client = mlflow.MlflowClient()
    for _, row in assisted.iterrows():
        stored = difference_metrics(read_per_trial(client, row["run_id"], row["artifact_uri"]),
                                    read_per_trial(client, row["tags.vip.diffs_solo_run"]))
        logged = client.get_run(row["run_id"]).data.metrics
        assert stored and all(logged[k] == v or (np.isnan(v) and np.isnan(logged[k])) for k, v in stored.items())

    # a rerun skips every cell, also as one group of both pilots (same cells, same resume keys)
    r = vip_run(tmp_path, "-m", "pilots=[pd,human_good]", *GROUP[1:], "assistants=[none,pd]")
    assert r.returncode == 0 and r.stdout.count("skipped") == 4, r.stderr[-2000:]
    assert len(cell_runs(tmp_path)[1]) == 4

    # each cell run is the run of `pilot=P assistant=A` as a single cell: config (params),
    # resume key and numbers (exact: analytic and synthetic-human policies)
    from hydra import compose, initialize_config_dir
    from vip import tracking
    from vip.cells import CONF_DIR, prepare_cell, simulate_cell

    client = mlflow.MlflowClient()
    monkeypatch.chdir(tmp_path)  # the cells' relative store address is the sweep's, not the checkout's
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        for _, row in cells.iterrows():
            pilot, assistant = row["tags.mlflow.runName"].split("/")
            cell = prepare_cell(compose(config_name="config", overrides=[
                f"pilot={pilot}", f"assistant={assistant}", *GROUP[1:]]))
            assert row["tags.vip.resume_key"] == cell.key and row["tags.vip.baseline_key"] == cell.baseline
            params = client.get_run(row["run_id"]).data.params
            assert params == tracking.flatten(cell.container)
            _, _, per_trial, _, _ = simulate_cell(cell.rc)
            path = client.download_artifacts(row["run_id"], "per_trial_metrics.csv", str(tmp_path / row["run_id"]))
            pd.testing.assert_frame_equal(pd.read_csv(path, index_col="trial"), per_trial, check_dtype=False)


def test_a_group_of_several_rules_logs_each_cell_as_its_rule_alone(tmp_path, monkeypatch):
    """`responses=[...]`: the cells of three pilot-response rules in one engine call, each logged
    with its own rule's config, resume key, solo baseline and numbers (exact: analytic policies)."""
    rules = ["lagged_0.4", "onset_0.1", "ref_20"]
    tiny = ["pilot=human_good", "trial.duration_s=3", "trial.n_trials=2"]
    r = vip_run(tmp_path, *tiny, "assistants=[none,pd]", f"responses=[{','.join(rules)}]")
    assert r.returncode == 0, r.stderr[-2000:]
    _, cells = cell_runs(tmp_path)
    assert len(cells) == 6 and set(cells["status"]) == {"FINISHED"}
    assert cells["tags.vip.cell_group"].nunique() == 1 and cells["tags.vip.rule"].nunique() == 3
    assisted = cells[cells["tags.vip.assistant"] == "pd"]
    solo = cells[cells["tags.vip.assistant"] == "none"].set_index("tags.vip.baseline_key")["run_id"]
    assert (assisted["tags.vip.diffs_solo_run"].to_numpy() == solo[assisted["tags.vip.baseline_key"]].to_numpy()).all()

    from hydra import compose, initialize_config_dir
    from vip.cells import CONF_DIR, prepare_cell, simulate_cell

    client = mlflow.MlflowClient()
    monkeypatch.chdir(tmp_path)  # as above: the cells' store, not the checkout's
    per_rule = {}
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        for rule in rules:
            for assistant in ("none", "pd"):
                cell = prepare_cell(compose(config_name="config", overrides=[
                    *tiny, f"assistant={assistant}", f"response={rule}"]))
                row = cells[cells["tags.vip.resume_key"] == cell.key]
                assert len(row) == 1 and row["tags.vip.baseline_key"].item() == cell.baseline
                _, _, per_trial, _, _ = simulate_cell(cell.rc)
                path = client.download_artifacts(row["run_id"].item(), "per_trial_metrics.csv",
                                                 str(tmp_path / rule / assistant))
                pd.testing.assert_frame_equal(pd.read_csv(path, index_col="trial"), per_trial, check_dtype=False)
                per_rule[rule, assistant] = per_trial
    # the comparison can fail: the rules give the assisted cells different numbers
    assert not per_rule["lagged_0.4", "pd"].equals(per_rule["ref_20", "pd"])


@pytest.mark.parametrize("arg, expected", [
    ("assistants=[none,nonexistent]", "assistants entry 'nonexistent': Could not find 'assistant/nonexistent'"),
    ("assistants=[pd,none,pd]", "assistants=['pd', 'none', 'pd'] is invalid: expected distinct options (pd listed twice)"),
    ("assistants=[]", "assistants=[] is invalid: expected null or a non-empty list of assistant options"),
    ("assistants=pd", "assistants='pd' is invalid: expected null or a non-empty list"),
    ("pilots=[pd,nobody] assistants=[none]",
     "pilots entry 'nobody', assistants entry 'none': Could not find 'pilot/nobody'"),
    ("responses=[ref_60,late]", "responses entry 'late': Could not find 'response/late'"),
])
def test_bad_group_entry_gives_one_line_and_no_run(tmp_path, arg, expected):
    r = vip_run(tmp_path, "-m", "pilot=pd", *arg.split())
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("vip.run: error: ") and expected in lines[0], r.stderr
    assert not (tmp_path / "outputs").exists()


def test_a_cell_that_fails_while_logging_is_failed_and_the_group_goes_on(tmp_path, monkeypatch):
    from hydra import compose, initialize_config_dir
    import vip.cells as run

    monkeypatch.delenv("VIP_PARENT_RUN_ID", raising=False)
    real = run._log_cell

    def flaky(client, run_id, cfg, *args, **kwargs):
        if cfg.pilot.name == "pd":
            raise RuntimeError("disk full")
        return real(client, run_id, cfg, *args, **kwargs)

    monkeypatch.setattr(run, "_log_cell", flaky)
    store = [f"tracking.uri=sqlite:///{tmp_path}/outputs/mlflow.db",
             f"tracking.artifact_root={tmp_path}/outputs/mlartifacts", "tracking.log_trials=false",
             "tracking.log_plots=false", "trial.duration_s=1", "trial.n_trials=1", "assistant=pd"]
    with initialize_config_dir(config_dir=run.CONF_DIR, version_base="1.3"):
        cells = [run.prepare_cell(compose(config_name="config", overrides=[*store, f"pilot={p}"]))
                 for p in ("pd", "human_good")]  # the failing cell first: the one after it is still logged
        with pytest.raises(RuntimeError, match="disk full"):  # outside a sweep: raised once all are recorded
            run.run_cells(cells, grouped=True)
    _, runs = cell_runs(tmp_path)
    status = sorted(zip(runs["tags.mlflow.runName"], runs["status"]))
    assert status == [("human_good/pd", "FINISHED"), ("pd/pd", "FAILED")]
    assert set(runs.loc[runs["status"] == "FAILED", "tags.vip.error"]) == {"RuntimeError: disk full"}


def test_a_group_naming_an_unregistered_model_fails_before_anything_runs(tmp_path):
    r = vip_run(tmp_path, "-m", "pilots=[pd,human_good]", "assistants=[none,pd,ddpg]")
    assert r.returncode == 2
    errors = [line for line in r.stderr.splitlines() if "error" in line]  # (importing SB3 warns on stderr)
    assert len(errors) == 1 and errors[0].startswith("vip.run: error: model 'models:/vip-rl-ddpg@quick' is not "
                                                     "registered"), r.stderr
    assert errors[0].endswith("train it with: python -m vip.train model=rl/ddpg profile=quick")
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path}/outputs/mlflow.db")
    assert mlflow.search_runs(experiment_names=["vip"]).empty  # no sweep, no cell started


@pytest.fixture(scope="module")
def sb3_zips(tmp_path_factory):
    """Real SB3 zips (tiny networks, untrained): a SAC one and a DDPG one."""
    from stable_baselines3 import DDPG, SAC

    from vip.envs import BalanceEnv

    root = tmp_path_factory.mktemp("zips")
    for cls in (SAC, DDPG):
        cls("MlpPolicy", BalanceEnv(), seed=0, device="cpu", policy_kwargs={"net_arch": [8]},
            learning_starts=10).save(root / f"{cls.__name__.lower()}.zip")
    (root / "notes.zip").write_text("not a zip")
    import zipfile

    with zipfile.ZipFile(root / "other.zip", "w") as z:
        z.writestr("readme.txt", "a zip, but not one SB3 saved")
    return root


@pytest.mark.parametrize("args, expected", [
    ([], "assistant.path=None is invalid: expected an SB3 zip"),
    (["assistant.path={root}/absent.zip"], "assistant.path='{root}/absent.zip' is invalid: expected an SB3 zip (no such file)"),
    (["assistant.path={root}/notes.zip"], "assistant.path='{root}/notes.zip' is invalid: expected an SB3 zip (the file is not a zip archive)"),
    (["assistant.path={root}/other.zip"], "assistant.path='{root}/other.zip' is invalid: expected an SB3 zip (the zip holds no SB3 'data'"),
    (["assistant.path={root}/sac.zip", "assistant.algo=sax"], "assistant.algo='sax' is invalid: expected one of sac, ddpg, td3, ppo, a2c"),
    (["assistant.path={root}/sac.zip", "assistant.algo=ddpg"], "assistant.algo='ddpg' is invalid: expected sac ('{root}/sac.zip' holds a stable_baselines3.sac.policies policy)"),
])
def test_a_bad_external_assistant_is_one_line_before_anything_runs(tmp_path, sb3_zips, args, expected):
    r = vip_run(tmp_path, "-m", "assistant=external", "trial.seed=0,1", *(a.format(root=sb3_zips) for a in args))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("vip.run: error: " + expected.format(root=sb3_zips)), r.stderr
    assert not (tmp_path / "outputs").exists()  # no store, no sweep, no cell run


def test_an_external_zip_is_checked_against_the_algorithm_family_it_was_saved_by(sb3_zips):
    from vip.policies.rl import check_external

    check_external(str(sb3_zips / "sac.zip"), "SAC")
    check_external(str(sb3_zips / "ddpg.zip"), "ddpg")
    check_external(str(sb3_zips / "ddpg.zip"), "td3")  # DDPG is TD3's policy: either loads it
    with pytest.raises(ValueError, match=r"algo='sac' is invalid: expected ddpg or td3"):
        check_external(str(sb3_zips / "ddpg.zip"), "sac")


def test_a_good_external_assistant_runs(tmp_path, sb3_zips):
    r = vip_run(tmp_path, "assistant=external", f"assistant.path={sb3_zips}/sac.zip", "trial.duration_s=1",
                "trial.n_trials=1", "tracking.log_trials=false", "tracking.log_plots=false")
    assert r.returncode == 0, r.stderr[-2000:]
    _, cells = cell_runs(tmp_path)
    assert cells["status"].tolist() == ["FINISHED"] and cells["tags.vip.assistant"].tolist() == ["external"]
