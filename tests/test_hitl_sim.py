"""The study without people: the two-session pipeline end to end, and fine-tuning by model kind."""
import os

os.environ["SDL_VIDEODRIVER"] = "dummy"
os.environ["SDL_AUDIODRIVER"] = "dummy"

import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from tests.report_checks import markdown_table_problems  # noqa: E402
from vip import figures  # noqa: E402
from vip.hitl_sim import compose
from vip.simulated_study import simulate_study  # noqa: E402

ENV = {**os.environ, "MLFLOW_DISABLE_TELEMETRY": "true"}


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    """One MLflow store for the module (creating a sqlite store costs seconds)."""
    import mlflow

    root = tmp_path_factory.mktemp("mlflow")
    overrides = [f"tracking.uri=sqlite:///{root}/mlflow.db", f"tracking.artifact_root={root}/artifacts"]
    yield overrides
    mlflow.set_tracking_uri("")


@pytest.fixture(scope="module")
def small_study(tmp_path_factory, store):
    """Two simulated participants, both sessions at 2 × 2 s per task: a real small study folder."""
    out = tmp_path_factory.mktemp("hitl") / "sim"
    res = simulate_study(compose("hitl_sim", [f"study.out_dir={out}", "study.trial_duration_s=2.0",
                                              "study.trials_per_task=2", "study.simulation.participants=2",
                                              "finetune.evaluate.n_trials=2", "finetune.evaluate.duration_s=10",
                                              "mlflow=true", *store]), say=lambda m: None)
    return out, res


def test_two_simulated_participants_run_both_sessions_finetune_and_report(small_study):
    out, res = small_study
    assert res["participants"] == ["P01", "P02"]
    for p in ("P01", "P02"):
        for session, tasks in ((1, ("solo", "assisted", "coaching")),
                               (2, ("solo", "assisted_original", "assisted_finetuned"))):
            for task in tasks:
                for i in range(2):
                    assert (out / p / f"session{session}" / task / f"trial_{i}.parquet").exists()
                    meta = json.loads((out / p / f"session{session}" / task / f"trial_{i}.json").read_text())
                    # 2 s at 200 Hz on the simulated clock, 20 frames/s with frames up to 10 ms late
                    assert meta["clock"] == "FakeClock" and meta["n_steps"] == 400 and meta["slip_s"] == 0.0
                    assert 40 <= meta["frames"] <= 42 and meta["max_steps_per_frame_used"] <= 12
        survey = json.loads((out / p / "survey.json").read_text())
        assert len(survey["tasks"]) == 3
    ft = json.loads((out / "P01" / "session2" / "assisted_finetuned" / "trial_0.json").read_text())
    assert ft["assistant_version"] == "hitl" and ft["assistant"].endswith("_hitl")
    assert sum(res["finetuned"][k]["samples"] for k in ("A", "B")) > 0
    for key in ("A", "B"):
        f = res["finetuned"][key]
        assert f["alias"] == "hitl" and f["trials"] == 2
        if f["samples"]:
            assert f["people"] == 1 and f["loss_after"] <= f["loss_before"]
    from mlflow.tracking import MlflowClient

    client = MlflowClient()
    exp = client.get_experiment_by_name("hitl_sim")  # the simulated study's own experiment
    runs = client.search_runs([exp.experiment_id], "tags.`vip.kind` = 'human_task'", max_results=100)
    assert len(runs) == 2 * 6 and {r.data.tags["vip.task"] for r in runs} >= {"coaching", "assisted_finetuned"}
    tuned_runs = client.search_runs([exp.experiment_id], "tags.`vip.kind` = 'finetune'", max_results=100)
    assert sorted(r.data.tags["vip.assistant"] for r in tuned_runs) == ["A", "B"]
    assert client.get_experiment_by_name("human_ai") is None  # nothing of it in the real study's
    mv = client.get_model_version_by_alias("vip-pd-pd-soft", "hitl")
    assert float(mv.tags["kp"]) == pytest.approx(res["finetuned"]["A"]["kp_after"])
    paths = res["report"]["paths"]
    for name in ("report_md", "task_metrics", "wilcoxon", "follow", "disagreements", "survey", "differences",
                 "differences_png"):
        assert os.path.exists(paths[name]), name
    tm = pd.read_csv(paths["task_metrics"])
    assert tm["score"].notna().sum() == 2 * 5                   # every non-coaching task scored
    assert set(pd.read_csv(paths["wilcoxon"])["comparison"]) == {"S1T1 vs S2T1", "S2T1 vs S2T2"}
    assert 0.0 <= res["report"]["follow_rate"] <= 1.0


@pytest.mark.parametrize("study", ["human_ai", "hitl_sim"])
def test_the_report_command_reads_a_study_folder(small_study, tmp_path, study):
    """`python -m vip.report study=human_ai` (README) and `study=hitl_sim` (make hitl-sim) write the
    study report from the trial files, the same tables the simulation's own report wrote."""
    out, res = small_study
    r = subprocess.run([sys.executable, "-m", "vip.report", f"study={study}", f"study.out_dir={out}",
                        f"out_dir={tmp_path / 'reports'}"], cwd=tmp_path, env=ENV, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    written = tmp_path / "reports" / study
    for name in ("report.md", "task_metrics.csv", "wilcoxon.csv", "follow.csv", "disagreements.csv", "survey.csv",
                 "differences.csv", "differences.png"):
        assert (written / name).exists(), name
    for name in ("task_metrics", "wilcoxon", "follow", "differences"):
        pd.testing.assert_frame_equal(pd.read_csv(written / f"{name}.csv"), pd.read_csv(res["report"]["paths"][name]))
    assert markdown_table_problems((written / "report.md").read_text(), "report.md") == []
    assert figures.problems(written / "differences.png") == []


@pytest.mark.parametrize("folder, expected", [
    ("absent", "is invalid: no such folder; expected the folder a study's sessions wrote"),
    ("empty", "is invalid: no finished study trials under"),
])
def test_the_report_command_on_a_folder_without_a_study_is_one_line(tmp_path, folder, expected):
    (tmp_path / "empty").mkdir()
    r = subprocess.run([sys.executable, "-m", "vip.report", "study=human_ai", f"study.out_dir={tmp_path / folder}"],
                       cwd=tmp_path, env=ENV, capture_output=True, text=True, timeout=300)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("vip.report: error: study.out_dir=") and expected in lines[0], r.stderr


def test_follow_rate_applies_the_450_ms_window():
    from vip.study_report import follow_stats

    n = 400
    arrow = np.zeros(n, int)
    arrow[100:300] = 1                                           # one cue episode of 1 s
    pilot = np.zeros(n)
    pilot[200:250] = 0.5                                         # follows only after 500 ms
    frame = pd.DataFrame({"trial": 0, "arrow": arrow, "pilot_action": pilot})
    late = follow_stats(frame, dt_s=0.005)
    assert late["episodes"] == 1 and late["followed"] == 0 and late["rows_followed_in_window"] == 0
    pilot[150:160] = 0.5                                         # and also within 250 ms
    early = follow_stats(pd.DataFrame({"trial": 0, "arrow": arrow, "pilot_action": pilot}), dt_s=0.005)
    assert early["followed"] == 1 and early["rows_followed_in_window"] == 10


def _coach(tmp_path, assistant, key, n_trials=2, duration_s=3.0):
    """Session-1 coaching trials of a person who always pushes against the assistant."""
    import pygame

    pygame.init()
    from vip.play import store as files
    from vip.play.clock import FakeClock
    from vip.play.events import ScriptedEvents
    from vip.play.input import PolicyInput
    from vip.play.realtime import RealtimeTrial, TrialSpec
    from vip.policies.analytic import PDAssistant
    from vip.sim.physics import PhysicsParams

    for i in range(n_trials):
        r = RealtimeTrial(PhysicsParams(), TrialSpec(mode="coaching", duration_s=duration_s, prompts=False,
                                                     trial_index=i),
                          PolicyInput(PDAssistant(kp=-0.4, kd=-0.1), dead_zone=0.01), FakeClock(),
                          ScriptedEvents(None), assistant=assistant).run()
        files.save_trial(tmp_path / "P09" / "session1" / "coaching", i, r,
                         {"participant": "P09", "session": 1, "task": "coaching", "assistant_key": key,
                          "assistant_version": "original"})


def test_finetune_a_registered_torch_model(tmp_path, store):
    """The DL path for real: a small registered MLP is fine-tuned toward the person's direction and
    registered again with alias hitl; the bare name's original version is pinned."""
    import mlflow
    import torch

    from vip import registry, tracking
    from vip.finetuning.assistant import finetune
    from vip.models.mlp import MLPRegressor
    from vip.policies.dl import dl_policy
    from vip.study_models import finetuned_policy_config, original_policy_config

    cfg = compose("finetune", ["study=hitl_sim", "assistant_key=D", f"data_dir={tmp_path}", *store,
                               "dl.epochs=30", "evaluate.n_trials=2", "evaluate.duration_s=5"])
    exp = tracking.prepare_store(cfg["tracking"])
    torch.manual_seed(0)
    module = MLPRegressor(hidden=[16], sample_rate_hz=50.0, window_s=0.0)
    module.fit_normalization([0, 0, 0], [0.3, 1.0, 0.3], 0.0, 0.3)
    with mlflow.start_run(experiment_id=exp):  # not Default, whose artifacts would go to ./mlruns
        registry.log_torch(module, "vip-dl-test-mlp")
    entry = {"label": "MLP-test", "kind": "dl",
             "policy": {"name": "mlp_test", "_target_": "vip.policies.dl.dl_policy", "model": "models:/vip-dl-test-mlp"}}
    cfg["study"]["assistants"]["D"] = entry
    _coach(tmp_path, dl_policy("models:/vip-dl-test-mlp", name="mlp_test"), "D")
    out = finetune(cfg)
    assert out["kind"] == "dl" and out["alias"] == "hitl" and out["samples"] > 20
    assert out["loss_after"] < out["loss_before"]
    assert original_policy_config(entry)["model"] == "models:/vip-dl-test-mlp@original"
    tuned = dl_policy(finetuned_policy_config(entry)["model"])
    orig = dl_policy(original_policy_config(entry)["model"])
    w = np.zeros((4, 1, 4))
    w[:, 0, 0] = [-0.2, -0.1, 0.1, 0.2]
    assert not np.allclose(tuned.act(w, np.arange(4)), orig.act(w, np.arange(4)))
    assert "solo_before_crashes" in out and "solo_after_crashes" in out


def _register_sb3(algo, name, experiment_id):
    import mlflow

    from vip.envs import BalanceEnv
    from vip.policies.rl import sb3_class
    from vip.registry import log_sb3

    model = sb3_class(algo)("MlpPolicy", BalanceEnv(), seed=0, device="cpu",
                            policy_kwargs={"net_arch": [32, 32]}, learning_starts=10)
    with mlflow.start_run(experiment_id=experiment_id):  # as above
        log_sb3(model, {"algo": "sac" if algo == "sac" else "ddpg", "registered_name": name}, "quick")


@pytest.mark.slow
@pytest.mark.parametrize("kind,algo", [("rl", "sac"), ("rl", "ddpg"), ("sac_airl", "sac")])
def test_finetune_sb3_assistants(tmp_path, store, kind, algo):
    """SAC/DDPG by behaviour cloning of the actor, SAC-AIRL by more AIRL rounds (small models)."""
    from vip import tracking
    from vip.finetuning.assistant import finetune
    from vip.policies.rl import registered

    name = f"vip-rl-test-{kind}-{algo}"
    cfg = compose("finetune", ["study=hitl_sim", "assistant_key=R", f"data_dir={tmp_path}", *store,
                               "bc.epochs=20", "airl.timesteps=512", "airl.n_envs=2", "airl.gen_train_timesteps=64",
                               "evaluate.n_trials=2", "evaluate.duration_s=5"])
    _register_sb3(algo, name, tracking.prepare_store(cfg["tracking"]))
    cfg["study"]["assistants"]["R"] = {"label": name, "kind": kind,
                                       "policy": {"name": algo, "_target_": "vip.policies.rl.registered",
                                                  "model": f"models:/{name}@quick"}}
    _coach(tmp_path, registered(f"models:/{name}@quick", name=algo), "R", duration_s=2.0)
    out = finetune(cfg)
    assert out["alias"] == "hitl" and out["samples"] > 0 and out["version"] == "2"
    if kind == "rl":
        assert out["loss_after"] < out["loss_before"]
    registered(f"models:/{name}@hitl")


@pytest.mark.slow
def test_four_simulated_participants_at_paper_durations(tmp_path, store):
    """The study at its own sizes: every trial of every task, 6000 steps each (how long it takes:
    benchmarks/hitl_sim.py)."""
    out = tmp_path / "sim"
    res = simulate_study(compose("hitl_sim", [f"study.out_dir={out}", *store]), say=print)
    assert res["participants"] == ["P01", "P02", "P03", "P04"]
    metas = [json.loads(p.read_text()) for p in out.glob("P0*/session*/*/trial_*.json")]
    assert len(metas) == 4 * 2 * 3 * 3
    assert all(m["n_steps"] == 6000 and m["clock"] == "FakeClock" and m["slip_s"] == 0.0 for m in metas)
    assert set(res["finetuned"]) == {"A", "B"} and all(f["alias"] == "hitl" for f in res["finetuned"].values())


def test_the_finetune_command_fine_tunes_from_a_study_folder(small_study, store, tmp_path):
    """`python -m vip.finetune assistant=A data=<folder>` (the README's spelling) through Hydra:
    a new `hitl` version, the same one summary line fine-tuning prints inside the simulation."""
    out, res = small_study
    r = subprocess.run([sys.executable, "-m", "vip.finetune", "assistant=A", f"data={out}", "+study=hitl_sim",
                        "evaluate.n_trials=1", "evaluate.duration_s=2", *store], cwd=tmp_path, env=ENV,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    n = int(res["finetuned"]["A"]["samples"])
    assert f"[vip.finetune] A (pd): {n} samples from 1 people -> vip-pd-pd-soft v2 @hitl; solo crashes" in r.stdout


def test_the_command_spellings_are_the_configs_keys():
    from vip.finetune import hydra_overrides

    assert hydra_overrides(["assistant=A", "data=outputs/x", "+study=hitl_sim", "dl.epochs=3", "-m"]) == [
        "assistant_key=A", "data_dir=outputs/x", "study=hitl_sim", "dl.epochs=3", "-m"]


@pytest.mark.parametrize("module, args, expected", [
    ("vip.finetune", [], "assistant is required: expected assistant=<one of A, B, C, D, E>"),
    ("vip.finetune", ["study=hitl_sim", "assistant=Z"], "assistant='Z' is not in study.assistants: expected one of A, B"),
    ("vip.finetune", ["assistant=A", "target=person"], "target='person' is invalid: expected model_flipped or human"),
    ("vip.finetune", ["assistant=A", "bc.epoch=3"], "bc.epoch is not a known key: expected one of optimizer"),
    ("vip.finetune", ["assistant=A", "study=human"], "Could not find 'study/human'; available options in 'study'"),
    ("vip.hitl_sim", ["study.simulation.participant=2"], "study.simulation.participant is not a known key"),
    ("vip.hitl_sim", ["finetune.evaluate.trials=2"], "finetune.evaluate.trials is not a known key"),
    ("vip.hitl_sim", ["execute=sometimes"], "execute='sometimes' is invalid: expected one of human, lagged, onset, ref"),
    ("vip.hitl_sim", ["study=human_ai"], "study=human_ai has no study.simulation"),
    ("vip.hitl_sim", ["finetune.target=person"], "target='person' is invalid"),
])
def test_a_bad_command_line_is_one_line_before_anything_runs(tmp_path, module, args, expected):
    r = subprocess.run([sys.executable, "-m", module, *args], cwd=tmp_path, env=ENV, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 2, r.stderr[-2000:]
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{module}: error: ") and expected in lines[0], r.stderr
    assert not (tmp_path / "outputs").exists()


def test_there_is_a_fit_for_every_kind_a_config_may_choose():
    from vip.finetuning.config import KINDS
    from vip.finetuning.fits import FITS

    assert set(FITS) == set(KINDS)
