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
from vip.models import store as model_store
from vip.policies.base import StatelessPolicy
from vip.policies.rl import observation
from vip.registry import ModelNotRegistered
from vip.train import CONF_DIR, validate_train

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
    from vip.train import train

    result = train(train_cfg(store, "ddpg", "seed=1"))
    assert set(result) >= {"timesteps", "solo_crashes", "solo_mean_abs_theta_deg", "registered_version"}
    mv = MlflowClient().get_model_version_by_alias("vip-rl-ddpg", "quick")
    assert str(mv.version) == str(int(result["registered_version"]))
    run = MlflowClient().get_run(mv.run_id)
    assert run.info.run_name == "train/ddpg" and run.info.status == "FINISHED"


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
