"""`inference.runtime`: ONNX Runtime evaluates every network of the zoo within 1e-6 of torch eager
per call, a cell's trials come out within the float32 noise of the torch run, the choice reaches
the policies through vip.run, and a bad value is one line."""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
import torch

from vip import metrics
from vip.models.crash_gru import CrashGRU
from vip.models.recurrent import build
from vip.models.unrolled import Unrolled
from vip.policies import onnx_runtime
from vip.policies.crash import GRUCrashPredictor
from vip.policies.dl import DLPolicy
from vip.policies.inference import Inference, TorchNet
from vip.policies.onnx_runtime import OnnxNet
from vip.policies.rl import SB3Actor
from vip.sim.trigger import ACTOR_ASSISTANT

torch.set_num_threads(1)
TOLERANCE = 1e-6  # issue #16: a runtime is adoptable only where each call stays this close to eager
BATCHES = (1, 30, 330)  # one cell's trials … a whole cell group's rows
ONNX = Inference(runtime="onnx", auto={})
UNROLLED = Inference(runtime="auto", auto={a: "onnx_unrolled" for a in ("mlp", "rnn", "lstm", "gru", "crash_gru")})
ENV = {**os.environ, "MLFLOW_DISABLE_TELEMETRY": "true", "HYDRA_FULL_ERROR": "0"}


class CountingSession:
    """The real session, counting its runs: proof that the ONNX path computed an output."""

    def __init__(self, session):
        self.session, self.runs = session, 0

    def run(self, *args, **kwargs):
        self.runs += 1
        return self.session.run(*args, **kwargs)


def regressor(arch: str, head: str = "point", window_s: float = 0.2, seed: int = 0, activation: str | None = None):
    torch.manual_seed(seed)
    m = build(arch, window_s=window_s, sample_rate_hz=50.0, head=head, n_components=5,
              **({"activation": activation} if activation else {})).eval()
    m.fit_normalization([0.0, 0.1, 0.0], [0.2, 0.5, 0.3], 0.01, 0.3)
    return m


def windows(batch: int, samples: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.concatenate([rng.normal(0, 0.2, (batch, samples, 2)), rng.uniform(-1, 1, (batch, samples, 1)),
                           np.zeros((batch, samples, 1))], axis=2)


def on_onnx(policy, settings: Inference = ONNX):
    """`policy` moved to ONNX Runtime, its session counting runs."""
    policy.use_runtime(settings)
    net = policy.actor.net if hasattr(policy, "actor") else policy.net
    assert isinstance(net, OnnxNet)
    net.session = CountingSession(net.session)
    return net.session


def assert_within_tolerance_and_computed_by_ort(outputs: dict[int, tuple[np.ndarray, np.ndarray]], session):
    deviations = {b: float(np.max(np.abs(ort - eager))) for b, (eager, ort) in outputs.items()}
    assert all(dev <= TOLERANCE for dev in deviations.values()), deviations
    for b, (eager, ort) in outputs.items():
        assert ort.shape == eager.shape == (b,) and ort.dtype == eager.dtype == np.float64
    assert session.runs == len(outputs)
    # a different runtime, not the torch path again: some output differs in its last bits
    assert any(not np.array_equal(eager, ort) for eager, ort in outputs.values()), deviations


@pytest.mark.parametrize("arch, head, window_s, stochastic", [
    ("mlp", "point", 0.0, False),
    ("mlp", "point", 0.5, False),
    ("rnn", "point", 0.2, False),
    ("lstm", "point", 0.2, False),
    ("gru", "point", 0.2, False),
    ("lstm", "point", 0.5, False),
    ("lstm", "mixture", 0.2, False),   # an assistant: the mixture's mean
    ("lstm", "mixture", 0.2, True),    # a twin: one draw per update from given u, z
    ("mlp", "mixture", 0.2, True),
    ("gru", "mixture", 0.2, True),
])
def test_every_dl_network_on_onnx_is_within_1e6_of_eager_per_call(arch, head, window_s, stochastic):
    m = regressor(arch, head, window_s)
    eager = DLPolicy(m, "eager", stochastic=stochastic, spread=0.75)
    ort = DLPolicy(m, "ort", stochastic=stochastic, spread=0.75)
    session = on_onnx(ort)
    assert isinstance(eager.net, TorchNet) and not m.training  # the export leaves the shared model in eval mode
    outputs = {}
    for b in BATCHES:
        w, rows = windows(b, eager.window_samples, seed=b), np.arange(b)
        for pol in (eager, ort):  # equal generators: equal (u, z) per row
            pol.reset(b, [np.random.default_rng([7, r]) for r in rows])
        outputs[b] = (eager.act(w, rows), ort.act(w, rows))
    assert_within_tolerance_and_computed_by_ort(outputs, session)
    x = np.ascontiguousarray(windows(5, eager.window_samples, seed=1)[:, :, :3], dtype=np.float32)
    with torch.inference_mode():  # the torch path is still the module's own forward, bit for bit
        direct = m(torch.from_numpy(x)).numpy().astype(np.float64)
    assert np.array_equal(direct, DLPolicy(m, "again").act(windows(5, eager.window_samples, seed=1), np.arange(5)))


class SequenceOnly(torch.nn.Module):
    """A recurrent layer's output sequence as a module's only output (what the zoo's cores read)."""

    def __init__(self, layer):
        super().__init__()
        self.layer = layer

    def forward(self, x):
        return self.layer(x)[0]


def fused_ops(program, example: tuple[np.ndarray, ...]) -> set[str]:
    """The fused recurrent ops in `program`'s ONNX export."""
    import onnx

    return {n.op_type for n in onnx.load_from_string(onnx_runtime.export(program, example)).graph.node} & {"RNN", "LSTM", "GRU"}


@pytest.mark.parametrize("cell", ["rnn_tanh", "rnn_relu", "lstm", "gru"])
def test_an_unrolled_layer_is_the_layer_as_plain_products(cell):
    from vip.models.unrolled import unrolled

    torch.manual_seed(0)
    kind, _, act = cell.partition("_")
    layer = {"rnn": torch.nn.RNN, "lstm": torch.nn.LSTM, "gru": torch.nn.GRU}[kind](
        3, 16, num_layers=3, batch_first=True, dropout=0.2, **({"nonlinearity": act} if act else {})).eval()
    x = torch.randn(7, 11, 3)
    with torch.inference_mode():
        assert torch.max(torch.abs(Unrolled(layer)(x)[0] - layer(x)[0])) <= 1e-6
    wrapper = torch.nn.Sequential()
    wrapper.add_module("rnn", layer)
    flat = unrolled(wrapper)
    assert isinstance(flat.rnn, Unrolled) and wrapper.rnn is layer and flat.rnn.rnn is not layer  # a copy
    assert unrolled(torch.nn.Linear(3, 1)) is None
    example = (x.numpy(),)
    assert fused_ops(SequenceOnly(layer), example) == {kind.upper()} and not fused_ops(SequenceOnly(flat.rnn), example)
    with pytest.raises(ValueError, match="batch-first"):
        Unrolled(torch.nn.GRU(3, 4))


@pytest.mark.parametrize("arch, head, window_s, stochastic, activation", [
    ("rnn", "point", 0.2, False, "tanh"),
    ("rnn", "point", 0.3, False, "relu"),
    ("rnn", "mixture", 0.3, True, "tanh"),   # the Medium MARS twin's form: a sampling RNN
    ("lstm", "point", 0.2, False, None),
    ("gru", "mixture", 0.2, True, None),
])
def test_every_recurrent_network_unrolled_on_onnx_is_within_1e6_of_eager_per_call(arch, head, window_s,
                                                                                   stochastic, activation):
    m = regressor(arch, head, window_s, activation=activation)
    eager = DLPolicy(m, "eager", stochastic=stochastic, spread=0.75)
    flat = DLPolicy(m, "unrolled", stochastic=stochastic, spread=0.75)
    fused = DLPolicy(m, "fused", stochastic=stochastic, spread=0.75)
    session = on_onnx(flat, UNROLLED)
    fused.use_runtime(ONNX)
    assert flat.net.runtime == "onnx_unrolled" and fused.net.runtime == "onnx"
    assert type(getattr(m, arch)) is not Unrolled and not m.training  # the shared model is untouched
    outputs, differs = {}, []
    for b in BATCHES:
        w, rows = windows(b, eager.window_samples, seed=b), np.arange(b)
        for pol in (eager, flat, fused):
            pol.reset(b, [np.random.default_rng([7, r]) for r in rows])
        outputs[b] = (eager.act(w, rows), flat.act(w, rows))
        differs.append(not np.array_equal(outputs[b][1], fused.act(w, rows)))
    assert_within_tolerance_and_computed_by_ort(outputs, session)
    assert any(differs)  # another graph than the fused one, not the same session under another name


def test_the_crash_gru_on_onnx_is_within_1e6_of_eager_per_call():
    torch.manual_seed(0)
    m = CrashGRU().eval()
    eager, ort = GRUCrashPredictor(m), GRUCrashPredictor(m)
    session = on_onnx(ort)
    outputs = {}
    for b in BATCHES:
        w = windows(b, 50, seed=b)
        w[..., 0] *= 3  # |θ| up to the gate's range
        outputs[b] = (eager.act(w, np.arange(b)), ort.act(w, np.arange(b)))
    assert_within_tolerance_and_computed_by_ort(outputs, session)


@pytest.fixture(scope="module")
def sb3_models():
    """Untrained SB3 models with the zoo's actor sizes (SAC, DDPG and TD3 default MLPs)."""
    from stable_baselines3 import DDPG, SAC, TD3

    from vip.envs import BalanceEnv

    return {cls.__name__: cls("MlpPolicy", BalanceEnv(), seed=0, device="cpu", learning_starts=10)
            for cls in (SAC, DDPG, TD3)}


@pytest.mark.parametrize("algo, arch", [("SAC", "sac_actor"), ("DDPG", "td3_actor"), ("TD3", "td3_actor")])
def test_sb3_actors_on_onnx_are_within_1e6_of_eager_per_call(sb3_models, algo, arch):
    from vip.policies.rl import RLAssistant

    policy = sb3_models[algo].policy
    eager, ort = RLAssistant(SB3Actor(policy)), RLAssistant(SB3Actor(policy))
    assert eager.actor.arch == arch
    session = on_onnx(ort)
    outputs = {}
    for b in BATCHES:
        w = windows(b, 1, seed=b) * 5  # θ up to ±1 rad, ω up to ±2.5 rad/s
        outputs[b] = (eager.act(w, np.arange(b)), ort.act(w, np.arange(b)))
    assert_within_tolerance_and_computed_by_ort(outputs, session)
    obs = np.random.default_rng(0).normal(size=(7, 3)).astype(np.float32)
    expected = sb3_models[algo].predict(obs, deterministic=True)[0][:, 0]  # torch is still SB3's own action
    assert np.array_equal(eager.actor(obs), expected.astype(np.float64))


def test_one_session_per_model_and_variant_and_auto_picks_per_architecture():
    lstm, gru = regressor("lstm", "mixture"), regressor("gru")
    a, b = DLPolicy(lstm, "a", stochastic=True, spread=0.5), DLPolicy(lstm, "b", stochastic=True, spread=0.5)
    a.use_runtime(ONNX)
    b.use_runtime(ONNX)
    assert a.net.session is b.net.session  # exported once per process
    mean = DLPolicy(lstm, "mean")
    mean.use_runtime(ONNX)
    other = DLPolicy(lstm, "wider", stochastic=True, spread=1.0)
    other.use_runtime(ONNX)
    assert len({id(p.net.session) for p in (a, mean, other)}) == 3
    assert set(onnx_runtime._SESSIONS[lstm]) == {("sample", 0.5), ("forward",), ("sample", 1.0)}
    auto = Inference(runtime="auto", auto={"lstm": "onnx", "gru": "torch", "rnn": "onnx_unrolled"})
    pilots = [DLPolicy(lstm, "l"), DLPolicy(gru, "g"), DLPolicy(regressor("rnn"), "r"),
              GRUCrashPredictor(CrashGRU().eval())]
    for p in pilots:
        p.use_runtime(auto)
    assert [p.net.runtime for p in pilots] == ["onnx", "torch", "onnx_unrolled", "torch"]  # unlisted (crash_gru): torch


# --- a cell group through vip.run on both runtimes --------------------------------------------------


def balancing(arch: str, head: str, kp: float, kd: float, seed: int, steps: int = 300):
    """A small network fitted in seconds to the PD law d = −(kp·θ + kd·ω) on its newest sample, so
    the pendulum it flies stays up: a falling pendulum multiplies any difference by e every ~0.4 s
    (in either runtime, or between two batch sizes of torch), one that balances damps it."""
    torch.manual_seed(seed)
    m = build(arch, window_s=0.2, sample_rate_hz=50.0, head=head, n_components=3, hidden_size=32,
              num_layers=2, fc=[32], residual=False)
    m.fit_normalization([0.0, 0.0, 0.0], [0.15, 0.4, 0.3], 0.0, 0.1)
    scale = torch.tensor([0.15, 0.4, 0.3])
    g = torch.Generator().manual_seed(seed)
    opt = torch.optim.Adam(m.parameters(), lr=3e-3)
    m.train()
    for _ in range(steps):
        x = torch.randn(256, 11, 3, generator=g) * scale
        loss = m.loss(x, (-(kp * x[:, -1, 0] + kd * x[:, -1, 1])).clamp(-1, 1))
        opt.zero_grad()
        loss.backward()
        opt.step()
    return m.eval()


@pytest.fixture(scope="module")
def cell_store(tmp_path_factory):
    """A real store holding a sampling LSTM twin (role good_mars) and a GRU assistant (gru_g_0.2,
    @quick) that balance, a crash GRU (@quick), and an SB3 SAC zip for assistant=external."""
    import mlflow
    from stable_baselines3 import SAC

    from vip import registry, tracking
    from vip.envs import BalanceEnv
    from vip.twins.fit import point_role

    root = tmp_path_factory.mktemp("onnx_cells")
    section = {"uri": f"sqlite:///{root}/mlflow.db", "artifact_root": str(root / "art"), "experiment": "vip"}
    exp = tracking.prepare_store(section)
    torch.manual_seed(1)
    crash = CrashGRU().eval()
    with torch.no_grad():
        crash.out.bias.fill_(3.0)  # P(crash) ≈ 0.95, over the 0.8 threshold: the assistants act beyond 12°
    with mlflow.start_run(experiment_id=exp):
        twin = registry.log_torch(balancing("lstm", "mixture", 0.6, 0.2, seed=2), "vip-dl-lstm-good-w0.2-mars")
        helper = registry.log_torch(balancing("gru", "point", 0.3, 0.12, seed=3), "vip-dl-gru-good-w0.2-mars")
        predictor = registry.log_torch(crash, "vip-crash-gru")
    point_role("vip-twin-good-mars", "good_mars", twin, spread=0.5)
    registry.set_alias(helper.name, "quick", helper.version)
    registry.set_alias(predictor.name, "quick", predictor.version)
    SAC("MlpPolicy", BalanceEnv(), seed=0, device="cpu", learning_starts=10).save(root / "sac.zip")
    return root, section


def group_cells(cell_store, runtime: str, *more: str):
    from hydra import compose, initialize_config_dir

    from vip.cells import CONF_DIR, prepare_cell

    root, section = cell_store
    common = ["pilot=good_mars", "crash_predictor=gru", "crash_predictor.evaluate=always",
              "trial.assistant_evaluate=always", "trial.n_trials=3",
              "trial.duration_s=8", f"tracking.uri={section['uri']}", f"tracking.artifact_root={section['artifact_root']}",
              f"inference.runtime={runtime}", *more]
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        return [prepare_cell(compose(config_name="config", overrides=[*common, *extra])) for extra in (
            ["assistant=gru_g_0.2"], ["assistant=external", f"assistant.path={root}/sac.zip"], ["assistant=none"])]


def test_a_cell_group_on_onnx_gives_the_torch_trials_within_float32_noise(cell_store):
    from vip.cells import simulate_group

    cells = {rt: group_cells(cell_store, rt) for rt in ("torch", "onnx")}
    logs = {rt: simulate_group([c.rc for c in cs])[0] for rt, cs in cells.items()}
    for torch_log, onnx_log in zip(logs["torch"], logs["onnx"]):
        # per step: the README's float32 batch-size noise (deflections ~1e-7, θ under 1e-6 rad)
        assert np.array_equal(torch_log.crash, onnx_log.crash) and np.array_equal(torch_log.actor, onnx_log.actor)
        for column in ("d", "pilot_action", "assistant_action", "crash_prob"):
            a_t, a_o = getattr(torch_log, column), getattr(onnx_log, column)
            assert np.array_equal(np.isnan(a_t), np.isnan(a_o)), column
            assert np.nan_to_num(np.abs(a_o - a_t)).max() <= 1e-6, column
        assert np.max(np.abs(onnx_log.theta_rad - torch_log.theta_rad)) <= 1e-6
        # per trial: the cell's metrics
        m_t, m_o = (metrics.per_trial(log.to_frame()) for log in (torch_log, onnx_log))
        assert (m_t["crashes"] == m_o["crashes"]).all()
        assert np.allclose(m_o["mean_abs_theta_deg"], m_t["mean_abs_theta_deg"], rtol=0, atol=1e-6 * 180 / np.pi)
        assert np.allclose(m_o["mean_abs_d"], m_t["mean_abs_d"], rtol=0, atol=1e-6)

    # ONNX Runtime computed them: the solo cell's flight is the twin's alone, not torch's bit for bit,
    # and each registered network the group loaded (cached per process) has its session
    assert not np.array_equal(logs["torch"][2].pilot_action, logs["onnx"][2].pilot_action)
    from vip import registry

    for ref, variant in (("models:/vip-twin-good-mars@good_mars", ("sample", 0.5)),
                         ("models:/vip-dl-gru-good-w0.2-mars@quick", ("forward",)),
                         ("models:/vip-crash-gru@quick", ("forward",))):
        assert variant in onnx_runtime._SESSIONS.get(registry.load_torch(ref), {}), ref
    for log in logs["torch"][:2]:  # beyond 12° the assisted cells' pilot takes the assistant's cues
        assert (log.actor == ACTOR_ASSISTANT).sum() > 0

    # keys: torch cells keep the keys of a config without the section; onnx cells are other runs
    from vip import tracking
    from vip.cells import semantic_config

    for t, o in zip(cells["torch"], cells["onnx"]):
        before = {k: v for k, v in t.container.items() if k != "inference"}
        assert t.key == tracking.resume_key(semantic_config(before))
        assert o.key != t.key and o.baseline != t.baseline
    assert len({c.baseline for c in cells["onnx"]}) == 1  # an onnx solo cell is its assisted cells' baseline


def test_build_cell_puts_the_networks_on_the_configured_runtime(cell_store):
    from vip.cells import build_cell

    table = "inference.auto={lstm: onnx, gru: torch, sac_actor: torch, crash_gru: torch}"  # the LSTM pilot only
    for runtime, expected in (("torch", ["torch"] * 4), ("onnx", ["onnx"] * 4),
                              ("auto", ["onnx", "torch", "torch", "torch"])):
        gru_cell, sac_cell, _ = group_cells(cell_store, runtime, table)
        pilot, assistant, gate = build_cell(gru_cell.rc)
        sac = build_cell(sac_cell.rc)[1]
        assert [pilot.net.runtime, assistant.net.runtime, sac.actor.net.runtime, gate.predictor.net.runtime] == expected


@pytest.mark.parametrize("arg, expected", [
    ("inference.runtime=tensorrt", "inference.runtime='tensorrt' is invalid: expected one of torch, onnx, auto"),
    ("inference.auto.lstm=fast", "inference.auto.lstm='fast' is invalid: expected one of torch, onnx, onnx_unrolled"),
    ("+inference.auto.transformer=onnx", "inference.auto.transformer is not a known key: expected one of mlp, rnn"),
])
def test_a_bad_runtime_is_one_line_and_exit_2(tmp_path, arg, expected):
    r = subprocess.run([sys.executable, "-m", "vip.run", arg], cwd=tmp_path, env=ENV, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("vip.run: error: " + expected), r.stderr
    assert not (tmp_path / "outputs").exists()


def default_runtimes() -> Inference:
    """conf/inference/default.yaml: the runtimes a grid's networks run on."""
    import yaml

    from vip.config import CONF_DIR

    section = yaml.safe_load(open(os.path.join(CONF_DIR, "inference", "default.yaml")))
    return Inference(runtime=section["runtime"], auto=section["auto"])


@pytest.mark.parametrize("arch, window_s, activation", [
    ("mlp", 0.2, None), ("rnn", 0.3, "tanh"), ("lstm", 0.2, None), ("gru", 0.3, None),
])
def test_a_twin_and_the_crash_gru_give_each_row_the_same_bits_in_any_batch(arch, window_s, activation):
    """A sampling twin and the crash GRU on their default runtimes compute every row alone: which
    other rows share a call (the cells of its group, a repeated window left out by unique_rows)
    cannot change a row's numbers. (The DL assistants' mixture means do not have this property:
    their last bits move with the batch, ~1e-7, which is why regrouping a sweep's cells by
    anything but assistant moves their trials.)"""
    settings = default_runtimes()
    twin = DLPolicy(regressor(arch, "mixture", window_s, activation=activation), "twin", stochastic=True, spread=0.75)
    twin.use_runtime(settings)
    torch.manual_seed(0)
    crash = GRUCrashPredictor(CrashGRU().eval())
    crash.use_runtime(settings)
    rng = np.random.default_rng(5)
    x = rng.normal(0, 0.3, (400, twin.window_samples, 3)).astype(np.float32)
    u, z = rng.uniform(size=400).astype(np.float32), rng.normal(size=400).astype(np.float32)
    c = rng.normal(0, 0.3, (400, 50, 4)).astype(np.float32)
    whole_twin, whole_crash = twin.net(x, u, z), crash.net(c)
    for b in (1, 2, 5, 29, 64, 193, 330):
        for _ in range(3):
            i = np.sort(rng.choice(400, size=b, replace=False))
            assert np.array_equal(twin.net(x[i], u[i], z[i]), whole_twin[i]), (arch, b)
            assert np.array_equal(crash.net(c[i]), whole_crash[i]), b
