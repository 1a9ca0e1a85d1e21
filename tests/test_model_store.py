"""Pickle-free model storage (vip.models.store, vip.registry) in a real MLflow sqlite store: every
kind of model round-trips bit for bit, is logged with a signature and an input example, loads in
a fresh process from the store alone, and a version holding a pickle is refused — with one line,
and without running the pickled code."""
import json
import os
import subprocess
import sys
from pathlib import Path

import mlflow
import numpy as np
import pytest
import torch
import yaml

from vip import registry, tracking
from vip.models import store
from vip.models.crash_gru import CrashGRU
from vip.models.recurrent import build

ENV = {**os.environ, "MLFLOW_DISABLE_TELEMETRY": "true", "HYDRA_FULL_ERROR": "0"}


class RunsCodeWhenUnpickled:
    """Unpickling it creates `marker`: the proof that a loader ran code from the store."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (self.marker,))


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    root = tmp_path_factory.mktemp("store")
    exp = tracking.prepare_store({"uri": f"sqlite:///{root}/mlflow.db", "artifact_root": str(root / "mlartifacts"),
                                  "experiment": "test"})
    mlflow.set_experiment(experiment_id=exp)
    yield root
    mlflow.end_run()


def networks():
    torch.manual_seed(0)
    mixture = build("lstm", window_s=0.2, sample_rate_hz=50.0, hidden_size=16, num_layers=2, fc=[8], dropout=0.2,
                    head="mixture", n_components=3, subset="good", source="mars")
    mixture.fit_normalization([0.1, 0.2, 0.3], [1.0, 2.0, 3.0], 0.05, 0.5)
    mlp = build("mlp", window_s=0.0, sample_rate_hz=50.0, hidden=[12, 6], activation="relu", residual=False)
    rnn = build("rnn", window_s=0.1, sample_rate_hz=200.0, hidden_size=8, num_layers=1, fc=[], activation="relu")
    crash = CrashGRU(hidden=8, layers=2, dense=5)
    crash.fit_normalization(np.random.default_rng(0).normal(size=(30, 50, 4)))
    return {"vip-dl-lstm-good-w0.2-mars": mixture, "vip-dl-mlp-good-w0-mars": mlp,
            "vip-dl-rnn-good-w0.1-mars": rnn, "vip-crash-gru": crash}


def sb3_model(algo):
    from vip.envs import BalanceEnv
    from vip.policies.rl import sb3_class

    model = sb3_class(algo)("MlpPolicy", BalanceEnv(), seed=0, device="cpu", policy_kwargs={"net_arch": [16, 16]},
                            learning_starts=10)
    model.learn(40)
    return model


def observations(n=32, seed=0):
    from vip.policies.rl import observation

    rng = np.random.default_rng(seed)
    return observation(rng.uniform(-1.0, 1.0, n), rng.uniform(-6.0, 6.0, n))


def test_architecture_rebuilds_every_network_class():
    for module in networks().values():
        twin = type(module)(**module.architecture())
        shapes = {k: v.shape for k, v in module.state_dict().items()}
        assert {k: v.shape for k, v in twin.state_dict().items()} == shapes
        assert twin.architecture() == module.architecture()


def test_rebuilding_a_model_leaves_torchs_generator_where_it_was(tmp_path):
    """A network's or an SB3 policy's constructor draws initial weights; a load must not move the
    generator, or a seeded warm start would depend on whether the process had loaded the model
    before (the cache then builds nothing)."""
    nets, sb3 = networks(), sb3_model("sac")
    paths = [store.save_network(m, tmp_path / name) for name, m in nets.items()]
    paths.append(store.save_sb3(sb3, tmp_path / "sac", "sac"))
    for path in paths:
        torch.manual_seed(0)
        before = torch.get_rng_state()
        store.load(path)
        assert torch.equal(torch.get_rng_state(), before), path.name


def test_every_kind_round_trips_with_a_signature_and_no_pickle(root):
    from vip.policies.dl import dl_policy
    from vip.policies.rl import registered

    nets = networks()
    sb3 = {algo: sb3_model(algo) for algo in ("sac", "ddpg")}
    with mlflow.start_run():
        for name, module in nets.items():
            registry.log_torch(module, name)
        for algo, model in sb3.items():
            registry.log_sb3(model, {"algo": f"{algo}_bc", "registered_name": f"vip-rl-{algo}_bc"}, "quick")
        registry.log_pd("vip-pd-test", 0.3, 0.12)

    for name, module in nets.items():
        loaded = registry.load_torch(name)
        assert type(loaded) is type(module) and loaded is not module and not loaded.training
        x = torch.from_numpy(store.network_example(module))
        with torch.no_grad():
            assert torch.equal(loaded(x), module.eval()(x))
        assert mlflow.pyfunc.load_model(f"models:/{name}/1").predict(x.numpy()).tolist() == \
            module(x).detach().double().numpy().tolist()
    twin = dl_policy("models:/vip-dl-lstm-good-w0.2-mars", stochastic=True)
    assert twin.stochastic and torch.equal(twin.module.x_std, nets["vip-dl-lstm-good-w0.2-mars"].x_std)

    obs = observations()
    for algo, model in sb3.items():
        expected = model.predict(obs, deterministic=True)[0][:, 0].astype(np.float64)
        assert np.array_equal(registered(f"models:/vip-rl-{algo}_bc@quick").actor(obs), expected)
        assert np.array_equal(mlflow.pyfunc.load_model(f"models:/vip-rl-{algo}_bc@quick").predict(obs), expected)
    pd_model = mlflow.pyfunc.load_model("models:/vip-pd-test/1")
    assert np.allclose(pd_model.predict(np.array([[0.1, -1.0]])), [-(0.3 * 0.1 + 0.12 * -1.0)])

    # The acceptance rule over the whole artifact store: nothing pickled, every MLmodel signed.
    art = root / "mlartifacts"
    assert store.pickled_parts(art) == []
    mlmodels = sorted(art.rglob("MLmodel"))
    assert len(mlmodels) == len(nets) + len(sb3) + 1
    for f in mlmodels:
        meta = yaml.safe_load(f.read_text())
        assert meta["signature"]["inputs"] and meta["saved_input_example_info"]["artifact_path"]
        assert meta["flavors"]["python_function"]["loader_module"] == "vip.models.store"
        assert (f.parent / meta["saved_input_example_info"]["artifact_path"]).exists()


def test_an_sb3_assistant_is_rebuilt_trainable_with_every_state(root, tmp_path):
    """What fine-tuning needs: the full algorithm, its optimisers, SAC's entropy coefficient and
    the action noise (which SB3 wraps per env when it trains on several)."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.noise import NormalActionNoise, VectorizedActionNoise

    from vip.envs import BalanceEnv
    from vip.policies.rl import sb3_class

    model = sb3_class("sac")("MlpPolicy", make_vec_env(BalanceEnv, n_envs=2, seed=0), seed=0, device="cpu",
                             policy_kwargs={"net_arch": [16, 16]}, learning_starts=10,
                             action_noise=NormalActionNoise(np.zeros(1), np.full(1, 0.2)))
    model.learn(40)
    assert isinstance(model.action_noise, VectorizedActionNoise)
    with mlflow.start_run():
        registry.log_sb3(model, {"algo": "sac", "registered_name": "vip-rl-test-sac"}, "quick")
    with registry.model_files("models:/vip-rl-test-sac@quick") as (_, local):
        spec_dir = store.spec_file(local).parent
        full = store.load_sb3_algorithm(spec_dir, learning_rate=0.0)
        trainable = store.load_sb3_algorithm(spec_dir, env=make_vec_env(BalanceEnv, n_envs=1, seed=0),
                                             learning_rate=1e-3)
    for name, state in model.get_parameters().items():
        got = full.get_parameters()[name]
        if name == "policy":
            assert all(torch.equal(state[k], got[k]) for k in state)
        else:
            assert json.dumps(state["param_groups"][0]["betas"]) == json.dumps(got["param_groups"][0]["betas"])
    assert torch.equal(full.log_ent_coef, model.log_ent_coef) and full.ent_coef == "auto"
    assert full.batch_size == model.batch_size and full.train_freq == model.train_freq
    assert isinstance(full.action_noise, NormalActionNoise) and full.action_noise._sigma.tolist() == [0.2]
    trainable.learn(30)  # collects and trains
    assert trainable.num_timesteps == 30


def test_an_external_sb3_zip_acts_without_unpickling_its_data(root, tmp_path, monkeypatch):
    import pickle

    from vip.policies.rl import external

    model = sb3_model("ddpg")
    path = tmp_path / "ddpg.zip"
    model.save(str(path))

    def refuse(*args, **kwargs):
        raise AssertionError("something was unpickled")

    monkeypatch.setattr(pickle, "loads", refuse)   # SB3 decodes `data` with cloudpickle.loads = pickle.loads
    monkeypatch.setattr("cloudpickle.loads", refuse)
    obs = observations()
    got = external(path=str(path), algo="ddpg").actor(obs)
    assert np.array_equal(got, model.predict(obs, deterministic=True)[0][:, 0].astype(np.float64))
    with pytest.raises(ValueError, match="expected an SB3 zip \\(no such file\\)"):
        external(path=str(tmp_path / "missing.zip"), algo="ddpg")


def _old_torch_version(module, name, experiment_id=None):
    """How models were logged before: a pickled torch module (what a user's store still holds)."""
    with mlflow.start_run(experiment_id=experiment_id):
        info = mlflow.pytorch.log_model(module, name="model", serialization_format="pickle",
                                        pip_requirements=registry.TORCH_REQUIREMENTS, registered_model_name=name)
    return str(info.registered_model_version)


def test_a_version_holding_a_pickle_is_refused_with_one_line_and_nothing_runs(root, tmp_path):
    from vip.policies.crash import gru_crash_predictor
    from vip.policies.dl import dl_policy
    from vip.policies.rl import registered

    # 1. a pickled torch module, as every DL and crash model was stored before
    name = "vip-dl-gru-med-w0.3f0.1-mars"
    version = _old_torch_version(build("gru", window_s=0.3, future_s=0.1, hidden_size=8, num_layers=1, fc=[4]), name)
    with pytest.raises(registry.PickledModel) as e:
        dl_policy(f"models:/{name}")
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(f"models:/{name}/{version} holds pickled code (")
    assert "data/model.pth" in msg and msg.endswith(
        "; retrain with `make models` (or `python -m vip.train model=dl/gru model.subset=med "
        "model.window_s=0.3 model.future_s=0.1`)")
    assert isinstance(e.value, registry.ModelNotRegistered)  # reported like a missing model everywhere

    # 2. a cloudpickled pyfunc, as every RL and PD model was stored before; its pickle runs code
    marker = tmp_path / "unpickled"

    class Wrapper(mlflow.pyfunc.PythonModel):
        def __init__(self):
            self.payload = RunsCodeWhenUnpickled(marker)

        def predict(self, context, model_input, params=None):
            return model_input

    with mlflow.start_run():
        mlflow.pyfunc.log_model(name="model", python_model=Wrapper(), registered_model_name="vip-rl-sac",
                                pip_requirements=["numpy"])
    marker.unlink(missing_ok=True)
    with pytest.raises(registry.PickledModel, match=r"^models:/vip-rl-sac/1 holds pickled code \(.*python_model"
                                                    r".*\); retrain with `make models` \(or `python -m vip\.train "
                                                    r"model=rl/sac`\)$"):
        registered("models:/vip-rl-sac")
    assert not marker.exists()
    mlflow.pyfunc.load_model("models:/vip-rl-sac/1")  # a loader that trusts the pickle runs it
    assert marker.exists()
    marker.unlink()

    # 3. vip's own layout, but a weights file that is a pickle of code, not a state dict
    files = store.save_network(CrashGRU(hidden=4, dense=2), tmp_path / "network")
    torch.save({"gru.weight_ih_l0": RunsCodeWhenUnpickled(marker)}, files / store.WEIGHTS)
    x = np.zeros((1, 50, 4), np.float32)
    with mlflow.start_run():
        mv = registry._log(files, "vip-crash-gru", x, np.zeros(1), registry.TORCH_REQUIREMENTS, {"kind": "network"})
    with pytest.raises(registry.PickledModel,
                       match=rf"^models:/vip-crash-gru/{mv.version} holds pickled code \(data/network/weights\.pt\); "
                             r"retrain with `make models` \(or `python -m vip\.train model=crash/gru`\)$"):
        gru_crash_predictor("vip-crash-gru")
    with pytest.raises(registry.PickledModel):
        registry.check("vip-crash-gru")
    assert not marker.exists()
    torch.load(files / store.WEIGHTS, weights_only=False)
    assert marker.exists()

    # 4. a class outside the allow-list is never imported or called
    files = store.save_network(CrashGRU(hidden=4, dense=2), tmp_path / "other")
    spec = json.loads((files / store.ARCHITECTURE).read_text())
    (files / store.ARCHITECTURE).write_text(json.dumps({**spec, "class": "os.system", "kwargs": {"command": "true"}}))
    with mlflow.start_run():
        mv = registry._log(files, "vip-crash-gru-other", x, np.zeros(1), registry.TORCH_REQUIREMENTS, {})
    with pytest.raises(registry.PickledModel, match=r"cannot be rebuilt \(architecture\.json names class 'os\.system'"):
        registry.load_torch("vip-crash-gru-other")


@pytest.fixture
def run_store(tmp_path):
    """A store of its own where `python -m vip.run` started in tmp_path finds it (outputs/); the
    process's MLflow URIs are put back afterwards. Returns a function: experiment name → its id."""
    previous = mlflow.get_tracking_uri(), mlflow.get_registry_uri()
    yield lambda name: tracking.prepare_store({"uri": f"sqlite:///{tmp_path}/outputs/mlflow.db",
                                               "artifact_root": str(tmp_path / "outputs" / "mlartifacts"),
                                               "experiment": name})
    mlflow.set_tracking_uri(previous[0])
    mlflow.set_registry_uri(previous[1])


def test_vip_run_refuses_a_pickled_model_before_anything_runs(root, tmp_path, run_store):
    """The preflight of `python -m vip.run`: exit 2 and one line naming the version and the command."""
    exp = run_store("vip")
    version = _old_torch_version(CrashGRU(hidden=4, dense=2), "vip-crash-gru", exp)
    registry.set_alias("vip-crash-gru", "quick", version)  # as its trainer aliased it
    r = subprocess.run([sys.executable, "-m", "vip.run", "pilot=pd", "assistant=pd", "crash_predictor=gru",
                        "trial.duration_s=1"], cwd=tmp_path, env=ENV, capture_output=True, text=True, timeout=300)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1, r.stderr[-2000:]
    assert lines[0].startswith(f"vip.run: error: models:/vip-crash-gru/{version} holds pickled code (")
    assert lines[0].endswith("retrain with `make models` (or `python -m vip.train model=crash/gru profile=quick`)")
    assert len(mlflow.search_runs(experiment_ids=[exp])) == 1  # the logging run; no cell ran


def test_a_model_loads_in_a_fresh_process_from_the_store_alone(root, tmp_path):
    """Another process, started elsewhere, with only the store's URI: the engine's loader and
    plain `mlflow.pyfunc` both rebuild the network (nothing cached, nothing from this process)."""
    module = networks()["vip-dl-lstm-good-w0.2-mars"]
    with mlflow.start_run():
        mv = registry.log_torch(module, "vip-dl-lstm-fresh-w0.2-mars")
    x = store.network_example(module)
    with torch.no_grad():
        expected = module.eval()(torch.from_numpy(x)).double().numpy()
    np.save(tmp_path / "x.npy", x)
    script = f"""
import json, mlflow, numpy as np, torch
from vip import registry
mlflow.set_tracking_uri({mlflow.get_tracking_uri()!r})
x = np.load("x.npy")
net = registry.load_torch("models:/{mv.name}/{mv.version}")
with torch.no_grad():
    a = net(torch.from_numpy(x)).double().numpy()
b = mlflow.pyfunc.load_model("models:/{mv.name}/{mv.version}").predict(x)
print(json.dumps({{"engine": a.tolist(), "pyfunc": b.tolist(), "class": type(net).__name__}}))
"""
    r = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, env=ENV, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["class"] == "RecurrentRegressor"
    assert out["engine"] == expected.tolist() and out["pyfunc"] == expected.tolist()


def test_a_cell_flies_the_versions_its_profiles_alias_names(tmp_path, run_store):
    """The configs name trained models `models:/<name>@${profile}`: a cell with a DL and an RL
    assistant and the crash predictor loads the aliased versions (not the newest), through the
    same loaders the grid uses, and tags each cell with the version it flew."""
    exp = run_store("training")
    nets = networks()
    with mlflow.start_run(experiment_id=exp):
        for name in ("vip-dl-mlp-good-w0-mars", "vip-crash-gru"):
            aliased = registry.log_torch(nets[name], name)
            registry.set_alias(name, "quick", aliased.version)
            registry.log_torch(nets[name], name)                      # newer, not aliased
        sac = registry.log_sb3(sb3_model("sac"), {"algo": "sac", "registered_name": "vip-rl-sac"}, "quick")
    r = subprocess.run([sys.executable, "-m", "vip.run", "pilot=pd", "assistants=[mlp_g_0,sac]",
                        "crash_predictor=gru", "trial.n_trials=1", "trial.duration_s=1"],
                       cwd=tmp_path, env=ENV, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    cells = mlflow.search_runs(experiment_names=["vip"], filter_string="tags.`vip.kind` = 'cell'")
    assert set(cells["status"]) == {"FINISHED"}
    flown = {row["tags.mlflow.runName"]: (row["tags.vip.assistant_model"], row["tags.vip.crash_predictor_model"])
             for _, row in cells.iterrows()}
    assert flown == {"pd/mlp_g_0": ("vip-dl-mlp-good-w0-mars/1", "vip-crash-gru/1"),
                     "pd/sac": (f"vip-rl-sac/{sac.version}", "vip-crash-gru/1")}
    assert set(cells["params.assistant.model"]) == {"models:/vip-dl-mlp-good-w0-mars@quick",
                                                    "models:/vip-rl-sac@quick"}
    assert set(cells["params.crash_predictor.model"]) == {"models:/vip-crash-gru@quick"}


def test_resolving_once_asks_the_registry_once_per_reference_within_its_scope(root, monkeypatch):
    with mlflow.start_run():
        first = registry.log_pd("vip-pd-scope", 0.3, 0.12)
        second = registry.log_pd("vip-pd-scope", 0.4, 0.1)
    registry.set_alias("vip-pd-scope", "quick", first.version)
    asked = []
    real = registry._resolve
    monkeypatch.setattr(registry, "_resolve", lambda *a: asked.append(a[0]) or real(*a))
    with registry.resolving_once():
        assert registry.resolve("models:/vip-pd-scope@quick").version == first.version
        registry.set_alias("vip-pd-scope", "quick", second.version)  # moved inside the scope: not seen
        assert registry.resolve("models:/vip-pd-scope@quick").version == first.version
        with pytest.raises(registry.ModelNotRegistered):  # a failure is raised each time, not kept
            registry.resolve("models:/vip-pd-missing@quick")
        with pytest.raises(registry.ModelNotRegistered):
            registry.resolve("models:/vip-pd-missing@quick")
    assert asked == ["models:/vip-pd-scope@quick", "models:/vip-pd-missing@quick", "models:/vip-pd-missing@quick"]
    assert registry.resolve("models:/vip-pd-scope@quick").version == second.version  # outside: asked again


def test_weights_files_are_checked_without_torch_and_objects_are_still_found(tmp_path):
    """The preflight's model check reads a weights file's pickle with pickletools: a state dict of
    tensors is known plain without importing torch; anything else goes to torch, which refuses it."""
    nets = networks()
    plain = store.save_network(next(iter(nets.values())), tmp_path / "plain")
    code = ("import sys; from vip.models import store; "
            f"print(store.pickled_parts({str(plain)!r}), 'torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["[]", "False"]

    (tmp_path / "module").mkdir()
    torch.save(next(iter(nets.values())), tmp_path / "module" / store.WEIGHTS)  # a pickled module
    assert not store._names_only_plain_globals(tmp_path / "module" / store.WEIGHTS)
    assert store.pickled_parts(tmp_path / "module") == [store.WEIGHTS]
    (tmp_path / "other").mkdir()  # plain, but with a global the scan does not list: torch decides
    torch.save({"w": torch.zeros(2, dtype=torch.float64)}, tmp_path / "other" / store.WEIGHTS)
    assert not store._names_only_plain_globals(tmp_path / "other" / store.WEIGHTS)
    assert store.pickled_parts(tmp_path / "other") == []
