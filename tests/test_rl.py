"""RL and imitation assistants at tiny budgets, through the real trainer, a real MLflow sqlite
store and the real assistant builders: train → register → load back → identical actions."""
from pathlib import Path

import mlflow
import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from mlflow.tracking import MlflowClient
from omegaconf import OmegaConf

from vip import registry, tracking
from vip.config import ConfigError, build_policy
from vip.mlflow_names import Tag
from vip.models import store as model_store
from vip.sim.policy import StatelessPolicy
from vip.policies.rl import observation
from vip.registry import ModelNotRegistered
from vip.config import CONF_DIR
from vip.training.job import validate_train

KINDS = ("sac", "ddpg", "sac_bc", "ddpg_bc", "sac_airl")
TINY = {  # budgets of a few hundred env steps / one short epoch, and a 2 × 1-s solo flight
    "sac": ["model.budget.quick.timesteps=200"],
    "ddpg": ["model.budget.quick.timesteps=200"],
    "sac_bc": ["model.budget.quick.epochs=1", "model.budget.quick.max_transitions=1500"],
    "ddpg_bc": ["model.budget.quick.epochs=1", "model.budget.quick.max_transitions=1500"],
    "sac_airl": ["model.budget.quick.timesteps=256", "model.airl.gen_train_timesteps=128"],
}


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    """A fresh sqlite store and a quick synthetic MARS population (the experts' source)."""
    from vip.data.generate import generate

    tmp = tmp_path_factory.mktemp("rl")
    gen = OmegaConf.load(Path(CONF_DIR) / "generate.yaml")
    gen.size, gen.out_dir = "quick", str(tmp / "data")
    generate(gen)
    overrides = [f"tracking.uri=sqlite:///{tmp}/mlflow.db", f"tracking.artifact_root={tmp}/mlartifacts",
                 f"data.mars.path={tmp}/data/mars/data_all.csv",
                 f"data.mars.proficiency_path={tmp}/data/mars/overall_proficiency.csv"]
    previous = mlflow.get_tracking_uri()
    yield {"tmp": tmp, "overrides": overrides}
    mlflow.end_run()
    mlflow.set_tracking_uri(previous)


def train_cfg(store, kind, *more):
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        return compose("train", overrides=[f"model=rl/{kind}", *store["overrides"], *TINY[kind],
                                           "model.evaluate.n_trials=2", "model.evaluate.duration_s=1.0", *more])


def assistant(store, name, *more):
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=[f"assistant={name}", *store["overrides"][:2], *more])
    tracking.prepare_store(OmegaConf.to_container(cfg.tracking, resolve=True))
    return build_policy(OmegaConf.to_container(cfg.assistant, resolve=True), "assistant")


def windows(n=64, seed=0):
    """Random current states (window of one sample), wide enough to reach saturated actions."""
    rng = np.random.default_rng(seed)
    w = np.zeros((n, 1, 4))
    w[:, 0, 0] = rng.uniform(-1.0, 1.0, n)
    w[:, 0, 1] = rng.uniform(-6.0, 6.0, n)
    return w


@pytest.mark.parametrize("kind", KINDS)
def test_train_register_load_identical_actions(store, kind):
    from vip.training import rl

    cfg = train_cfg(store, kind)
    c = validate_train(cfg)
    exp_id = tracking.prepare_store(c["tracking"])
    with mlflow.start_run(experiment_id=exp_id, run_name=f"train/{kind}") as run:
        model, figures = rl.fit(cfg)
    assert figures["solo_crashes"] >= 0 and figures["train_minutes"] > 0
    w = windows()
    expected = model.predict(observation(w[:, 0, 0], w[:, 0, 1]), deterministic=True)[0][:, 0]
    policy = assistant(store, kind)
    assert isinstance(policy, StatelessPolicy) and policy.window_samples == 1 and policy.sample_rate_hz == 50
    got = policy.act(w, np.arange(len(w)))
    assert got.shape == (len(w),) and np.array_equal(got, expected.astype(np.float64))
    pyfunc = mlflow.pyfunc.load_model(f"models:/vip-rl-{kind}@quick")
    assert np.array_equal(pyfunc.predict(observation(w[:, 0, 0], w[:, 0, 1])), got)
    client = MlflowClient()
    data = client.get_run(run.info.run_id).data
    assert {"solo_crashes", "solo_mean_abs_theta_deg", "train_minutes"} <= set(data.metrics)
    if kind in ("sac", "ddpg", "sac_airl"):
        steps = [m.step for m in client.get_metric_history(run.info.run_id, "train/crash_rate")]
        assert steps == sorted(steps) and len(steps) == figures["train_episodes"]
    else:
        assert "bc/test_mse" in data.metrics
    with registry.model_files(f"models:/vip-rl-{kind}@quick") as (mv, local):  # stored without pickles
        assert mv.run_id == run.info.run_id and model_store.pickled_parts(local) == []
        assert model_store.read_sb3_spec(model_store.spec_file(local).parent)["kind"] == kind
    # An external zip with the same contract gives the same actions.
    zip_path = store["tmp"] / f"{kind}_external.zip"
    model.save(str(zip_path))
    algo = "sac" if kind.startswith("sac") else "ddpg"
    ext = assistant(store, "external", f"assistant.path={zip_path}", f"assistant.algo={algo}")
    assert np.array_equal(ext.act(w, np.arange(len(w))), got)


def test_train_entry_point_end_to_end(store):
    """`vip.train.train` (what `python -m vip.train model=rl/ddpg` runs) opens the run and registers."""
    from vip.training.job import train

    result = train(train_cfg(store, "ddpg", "seed=1"))
    assert set(result) >= {"timesteps", "solo_crashes", "solo_mean_abs_theta_deg", "registered_version"}
    mv = MlflowClient().get_model_version_by_alias("vip-rl-ddpg", "quick")
    assert str(mv.version) == str(int(result["registered_version"]))
    run = MlflowClient().get_run(mv.run_id)
    # named by its registered model, in the experiment of training runs
    assert run.info.run_name == "vip-rl-ddpg seed=1" and run.info.status == "FINISHED"
    assert MlflowClient().get_experiment(run.info.experiment_id).name == "training"
    # tagged and described as the DL zoo's versions are
    assert {k: mv.tags[k] for k in ("algo", "sb3_algo", "seed", "profile", "train_command", "timesteps")} == {
        "algo": "ddpg", "sb3_algo": "ddpg", "seed": "1", "profile": "quick",
        "train_command": "python -m vip.train model=rl/ddpg profile=quick", "timesteps": "200"}
    assert float(mv.tags["solo_crashes"]) == result["solo_crashes"]
    assert mv.description.startswith("DDPG assistant (stable-baselines3 DDPG, 50 Hz")
    assert mv.description.endswith("Profile quick, seed 1. Train: python -m vip.train model=rl/ddpg profile=quick")


def test_missing_model_fails_at_once_with_the_train_command(store):
    with pytest.raises(ModelNotRegistered, match=r"python -m vip\.train model=rl/sac_airl profile=paper$"):
        assistant(store, "sac_airl", "assistant.model=models:/vip-rl-sac_airl@paper")


def test_external_without_path_is_a_one_line_config_error(store):
    with pytest.raises(ConfigError, match=r"^assistant\.path=None is invalid"):
        assistant(store, "external")


def test_validate_names_the_field(store):
    from vip.training import rl

    with pytest.raises(ConfigError, match=r"^model\.budget\.quick\.timesteps=0 is invalid"):
        rl.validate(train_cfg(store, "sac", "model.budget.quick.timesteps=0"))
    with pytest.raises(ConfigError, match=r"^data\.mars\.path=.* file not found"):
        rl.validate(train_cfg(store, "sac_bc", "data.mars.path=/nonexistent.csv"))
    with pytest.raises(ConfigError, match=r"^model\.evaluate\.max_crashes=-1 is invalid"):
        rl.validate(train_cfg(store, "ddpg", "model.evaluate.max_crashes=-1"))


def test_rl_zoo_experiment_sweeps_the_five(store):
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose("train", overrides=["experiment=rl_zoo", *store["overrides"]], return_hydra_config=True)
        models = str(cfg.hydra.sweeper.params.model).split(",")
        assert models == [f"rl/{k}" for k in KINDS]
        for m in models:
            job = compose("train", overrides=["experiment=rl_zoo", f"model={m}", *store["overrides"]],
                          return_hydra_config=True)  # as the command line's preflight composes it
            validate_train(job)
            assert job.model.registered_name == f"vip-rl-{m[3:]}"


@pytest.mark.parametrize("verdict, thresholds", [
    ("pass", ["model.evaluate.max_crashes=1000", "model.evaluate.max_mean_abs_theta_deg=60"]),
    ("fail", ["model.evaluate.max_crashes=0", "model.evaluate.max_mean_abs_theta_deg=0"]),
])
def test_solo_check_tags_the_run_and_the_registered_version(store, capsys, verdict, thresholds):
    """The thresholds decide; training finishes either way and says which in log, run and version."""
    from vip import registry
    from vip.training.job import train

    result = train(train_cfg(store, "ddpg", "force=true", *thresholds))
    assert result["solo_check_pass"] == (1.0 if verdict == "pass" else 0.0)
    line = [s for s in capsys.readouterr().out.splitlines() if "solo check" in s]
    assert len(line) == 1
    if verdict == "pass":
        assert "solo check passed:" in line[0] and " ≤ 1000, mean |θ| " in line[0] and "° ≤ 60°" in line[0]
    else:
        assert "solo check FAILED:" in line[0] and "° > 0°" in line[0]
    mv = MlflowClient().get_model_version_by_alias("vip-rl-ddpg", "quick")
    assert str(mv.version) == str(int(result["registered_version"]))
    assert mv.tags[Tag.SOLO_CHECK] == verdict
    run = MlflowClient().get_run(mv.run_id)
    assert run.info.status == "FINISHED" and run.data.tags[Tag.SOLO_CHECK] == verdict
    assert run.data.metrics["solo_check_pass"] == result["solo_check_pass"]
    assert registry.solo_check("models:/vip-rl-ddpg@quick") == verdict


def test_solo_check_of_a_version_without_one_is_none(store):
    from vip import registry

    client = MlflowClient()
    name = "vip-test-untagged"
    client.create_registered_model(name)
    with mlflow.start_run(experiment_id=tracking.prepare_store(
            OmegaConf.to_container(train_cfg(store, "ddpg").tracking, resolve=True))) as run:
        mlflow.log_text("x", "x.txt")
    client.create_model_version(name, f"runs:/{run.info.run_id}/x.txt", run.info.run_id)
    assert registry.solo_check(name) is None
    with pytest.raises(ModelNotRegistered):
        registry.solo_check("models:/vip-rl-nonexistent@quick")


def test_env_restart_after_crash_keeps_the_episode_going():
    """on_crash=restart: a crash is reported in info and followed by a new start, not an end."""
    from vip.envs import BalanceEnv

    envs = {mode: BalanceEnv(on_crash=mode, reset_theta_deg=50.0, reset_omega_deg_s=0.0, max_episode_steps=400)
            for mode in ("terminate", "restart")}
    out = {}
    for mode, env in envs.items():
        env.reset(seed=3)
        steps = []
        for _ in range(400):
            obs, _, term, trunc, info = env.step([0.0])  # no input: the pendulum falls
            steps.append((term, trunc, info["crashed"], abs(np.arctan2(obs[1], obs[0]))))
            if term or trunc:
                break
        out[mode] = steps
    first = next(i for i, s in enumerate(out["terminate"]) if s[2])
    assert out["terminate"][first][0] and len(out["terminate"]) == first + 1
    restart = out["restart"]
    assert restart[first][2] and not restart[first][0]          # the same crash, not an end
    assert restart[first][3] <= np.radians(50.0)                  # observed at the new start
    assert sum(s[2] for s in restart) >= 2 and restart[-1][1]   # falls again; truncated at 400
    with pytest.raises(ValueError, match="on_crash='x' is invalid"):
        BalanceEnv(on_crash="x")


def test_airl_demonstrations_replayed_through_the_env_dynamics():
    """experts.next_state=env: next states are what the learner's env makes of each expert step."""
    import pandas as pd

    from vip.envs import BalanceEnv
    from vip.training.rl import airl_transitions

    rng = np.random.default_rng(0)
    n = 50
    frame = pd.DataFrame({"trial_key": ["a"] * n, "phase": [3] * (n - 1) + [4],
                          "theta_rad": rng.uniform(-1.0, 1.0, n), "omega_rad_s": rng.uniform(-3, 3, n),
                          "d": rng.uniform(-1, 1, n).astype(np.float32)})
    recorded = airl_transitions(frame, 3)
    env = BalanceEnv()
    replayed = airl_transitions(frame, 3, env)
    assert np.array_equal(recorded.obs, replayed.obs) and np.array_equal(recorded.acts, replayed.acts)
    assert np.array_equal(recorded.next_obs, observation(frame.theta_rad[1:].to_numpy(), frame.omega_rad_s[1:].to_numpy()))
    for i in range(n - 1):
        env.reset(seed=0)
        env.theta_rad, env.omega_rad_s = float(frame.theta_rad[i]), float(frame.omega_rad_s[i])
        obs, _, term, _, _ = env.step(recorded.acts[i])
        assert np.array_equal(replayed.next_obs[i], obs) and replayed.dones[i] == term


def test_airl_keeps_the_generator_that_flew_best(store):
    """SAC-AIRL registers the checkpoint with the best validation solo (fewest crashes, then smallest
    mean |θ|), not simply the last one: its recorded validation figures name the step kept, and the
    kept generator flies that validation again with the same figures."""
    from vip.training import rl

    select = ["model.airl.select.every_timesteps=128", "model.airl.select.n_trials=2",
              "model.airl.select.duration_s=2.0"]
    cfg = train_cfg(store, "sac_airl", "model.budget.quick.timesteps=512", *select)
    c = validate_train(cfg)
    exp_id = tracking.prepare_store(c["tracking"])
    with mlflow.start_run(experiment_id=exp_id, run_name="train/sac_airl-select") as run:
        model, figures = rl.fit(cfg)
    client = MlflowClient()
    crashes = {m.step: m.value for m in client.get_metric_history(run.info.run_id, "train/val_crashes")}
    theta = {m.step: m.value for m in client.get_metric_history(run.info.run_id, "train/val_mean_abs_theta_deg")}
    assert len(crashes) == figures["selection_checkpoints"] == 4 and set(crashes) == set(theta)
    best = min(crashes, key=lambda step: (crashes[step], theta[step]))
    assert figures["selected_timesteps"] == best
    again = rl.fly_solo(model, None, {"n_trials": 2, "duration_s": 2.0, "seed": 1000})
    assert again["solo_crashes"] == crashes[best]
    assert again["solo_mean_abs_theta_deg"] == pytest.approx(theta[best], rel=1e-9)


def test_airl_selection_interval_is_checked(store):
    from vip.training import rl

    cfg = train_cfg(store, "sac_airl", "model.airl.select.every_timesteps=100")
    with pytest.raises(ValueError, match=r"^model\.airl\.select\.every_timesteps=100 is invalid: expected null or a "
                                         r"whole number ≥ gen_train_timesteps \(128\)$"):
        rl.fit(cfg)
