"""Crash predictor: labels, windows, registry round trip, the engine's gating, a tiny training run."""
from __future__ import annotations

import math

import mlflow
import numpy as np
import pandas as pd
import pytest
import torch
from omegaconf import OmegaConf

from vip.data import schema
from vip.models.crash_gru import CrashGRU
from vip.policies.analytic import PDAssistant, PDPilot
from vip.policies.crash import GRUCrashPredictor, gru_crash_predictor, model_input
from vip.registry import ModelNotRegistered, log_torch
from vip.sim import physics
from vip.sim.engine import CrashGate, TrialParams, simulate
from vip.training import crash_dataset as cd

torch.set_num_threads(1)
DT = 0.02  # 50 Hz
SENTINEL = 5.0  # θ on reset / crash rows: must never appear inside a window


def hand_made_trial(subject="aa_P1", censored_tail=150) -> pd.DataFrame:
    """10 reset rows, 200 balancing rows, a crash row at t = 4.2 s, 25 reset rows, then
    `censored_tail` balancing rows up to the trial end. ω carries t_s so windows can be checked
    for contiguity; θ is the sentinel outside balancing."""
    phase = [1] * 10 + [3] * 200 + [4] + [1] * 25 + [3] * censored_tail
    t = np.arange(len(phase)) * DT
    ph = np.array(phase)
    theta = np.where(ph == 3, 0.1 * np.sin(t), SENTINEL)
    return pd.DataFrame({"subject": subject, "day": 1, "trial": 1, "trial_key": f"1_{subject}/01",
                         "phase": ph, "t_s": t, "theta_rad": theta, "omega_rad_s": t,
                         "d": 0.1 * np.cos(3 * t)})


def test_labels_on_a_hand_made_trial():
    spec = cd.WindowSpec(window_s=1.0, horizon_s=0.8, step_s=0.2, sample_rate_hz=50.0, pad_start=False)
    segs = cd.segments(hand_made_trial())
    assert [s.crash_t_s for s in segs] == [pytest.approx(210 * DT), None]
    ws = cd.build_windows(segs, spec)
    first = ws.crash_id == 0
    # Segment 1: rows 10..209, window starts 0, 10, …, 150 (16 windows). Newest sample of window s
    # is row 10 + s + 49, t_crash − t_end = (200 − s − 49)·0.02 ≤ 0.8  ⇔  s ≥ 111 → s = 120…150.
    assert first.sum() == 16
    assert ws.label[first].tolist() == [0.0] * 12 + [1.0] * 4
    np.testing.assert_allclose(ws.time_to_crash_s[first][-4:], [0.62, 0.42, 0.22, 0.02], atol=1e-9)
    # Segment 2 ends without a crash: only windows whose whole 0.8-s horizon is observed are kept
    # (new end at row s + 49, (150 − s − 49)·0.02 ≥ 0.8 ⇔ s ≤ 61 → s = 0…60), all negative.
    second = ~first
    assert second.sum() == 7 and ws.label[second].sum() == 0
    # With censored=negative (Wang et al.) every window of that segment is kept as a negative.
    ws_neg = cd.build_windows(segs, cd.WindowSpec(censored="negative", pad_start=False))
    assert (ws_neg.crash_id == -1).sum() == 11 and ws_neg.label.sum() == 4


def test_start_padding_matches_the_engines_reset_fill():
    segs = cd.segments(hand_made_trial())
    ws = cd.build_windows(segs, cd.WindowSpec(pad_start=True))
    first = ws.crash_id == 0
    # Newest samples at rows 0, 10, …, 190 of the 200-row segment; positive iff (200 − e)·0.02 ≤ 0.8.
    assert first.sum() == 20 and ws.label[first].tolist() == [0.0] * 16 + [1.0] * 4
    assert ws.padded[first].tolist() == [True] * 5 + [False] * 15  # newest rows 0…40 < W − 1
    assert (~first).sum() == 12 and ws.label[~first].sum() == 0  # e ≤ 110 in the censored segment
    x = ws.gather()
    theta0 = segs[0].features[0, 1]
    np.testing.assert_allclose(x[0, :, 1], theta0, rtol=1e-6)       # all reset state θ₀ …
    assert np.all(x[0, :-1, [0, 2, 3]] == 0)                         # … with ω = d = flag = 0
    np.testing.assert_allclose(x[0, -1], segs[0].features[0], rtol=1e-6)  # newest = first real row


def test_windows_never_straddle_a_crash_or_reset():
    frame = pd.concat([hand_made_trial("aa_P1"), hand_made_trial("bb_P2", censored_tail=77)])
    segs = cd.segments(frame)
    for step in (None, 1):
        ws = cd.build_windows(segs, cd.WindowSpec(pad_start=False), step_samples=step)
        x = ws.gather()
        assert x.shape == (len(ws), 50, 4)
        assert np.abs(x[..., 1]).max() < SENTINEL - 1  # no reset/crash row inside a window
        np.testing.assert_allclose(np.diff(x[..., 0], axis=1), DT, atol=1e-5)  # contiguous in time
        assert np.all(ws.time_to_crash_s[ws.crash_id >= 0] > 0)


def test_destabilizing_flag_is_the_paper_definition():
    theta = np.array([0.1, 0.1, -0.1, 0.1, 0.1])
    omega = np.array([0.2, -0.2, -0.2, 0.2, 0.2])
    d = np.array([0.3, 0.3, -0.3, 0.0, -0.3])
    f = cd.features(theta, omega, d)
    assert f[:, 3].tolist() == [1.0, 0.0, 1.0, 0.0, 0.0]
    assert f[:, 0].tolist() == omega.tolist() and f[:, 1].tolist() == theta.tolist()


def test_split_by_person_holds_people_out():
    people = [f"p{i}" for i in range(10)]
    strata = {p: ("Good" if i < 5 else "Bad") for i, p in enumerate(people)}
    roles = cd.split_people(people, 0.2, 0.2, seed=0, strata=strata)
    assert sorted(roles) == sorted(people)
    assert sum(r == "test" for r in roles.values()) == 2 and sum(r == "val" for r in roles.values()) == 2
    assert {strata[p] for p, r in roles.items() if r == "test"} == {"Good", "Bad"}
    assert roles == cd.split_people(people, 0.2, 0.2, seed=0, strata=strata)


def _seeded_model(seed=0) -> CrashGRU:
    torch.manual_seed(seed)
    m = CrashGRU()
    rng = np.random.default_rng(seed)
    m.fit_normalization(np.stack([rng.normal(0, 0.5, (64, 50)), rng.normal(0, 0.3, (64, 50)),
                                  rng.normal(0, 0.3, (64, 50)), rng.integers(0, 2, (64, 50))], -1))
    return m.eval()


def test_normalisation_lives_in_the_module_and_the_flag_stays_raw():
    m = _seeded_model()
    assert m.feature_mean[3] == 0 and m.feature_std[3] == 1
    assert m.feature_std[0] == pytest.approx(0.5, rel=0.1) and "feature_mean" in m.state_dict()


def test_policy_reorders_engine_columns():
    w = np.zeros((1, 3, 4))
    w[0, :, 0] = [0.1, 0.2, 0.3]      # θ
    w[0, :, 1] = [1.0, 2.0, 3.0]      # ω
    w[0, :, 2] = [0.5, -0.5, 0.5]     # d
    x = model_input(w)
    assert x[0, :, 0].tolist() == [1.0, 2.0, 3.0] and x[0, :, 1].tolist() == [0.1, 0.2, 0.3]
    assert x[0, :, 3].tolist() == [1.0, 0.0, 1.0]


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    """One real sqlite store for the module (creating one costs seconds)."""
    tmp = tmp_path_factory.mktemp("mlflow")
    mlflow.set_tracking_uri(f"sqlite:///{tmp}/mlflow.db")
    exp = mlflow.create_experiment("t", artifact_location=(tmp / "art").as_uri())
    yield exp
    mlflow.end_run()


def test_save_register_load_gives_identical_probabilities(store):
    m = _seeded_model(3)
    with mlflow.start_run(experiment_id=store):
        mv = log_torch(m, "vip-crash-gru")
    pred = gru_crash_predictor("vip-crash-gru")
    assert pred.window_samples == 50 and pred.sample_rate_hz == 50.0
    rng = np.random.default_rng(1)
    w = np.stack([rng.normal(0, 0.2, (8, 50)), rng.normal(0, 0.5, (8, 50)), rng.uniform(-1, 1, (8, 50)),
                  np.zeros((8, 50))], -1)
    p_loaded = pred.act(w, np.arange(8))
    p_orig = GRUCrashPredictor(m).act(w, np.arange(8))
    assert p_loaded.shape == (8,) and np.all((p_loaded >= 0) & (p_loaded <= 1))
    np.testing.assert_array_equal(p_loaded, p_orig)
    assert gru_crash_predictor(f"models:/vip-crash-gru/{mv.version}").module is pred.module


def test_missing_model_names_the_train_command(store):
    with pytest.raises(ModelNotRegistered, match=r"python -m vip.train model=crash/gru profile=paper"):
        gru_crash_predictor("models:/vip-crash-gru@paper")


def test_engine_gated_mode_logs_nan_where_not_evaluated():
    p = physics.PhysicsParams()
    trial = TrialParams(n_trials=3, duration_s=10.0, seed=2)
    pred = GRUCrashPredictor(_seeded_model(1))
    pilot = PDPilot(delay_s=0.45, noise_sd=0.2)
    log = simulate(p, trial, pilot, PDAssistant(), CrashGate(pred, evaluate="gated"))
    steps = np.arange(log.n_steps)
    upd = steps % 4 == 0  # 50-Hz updates of the predictor
    a = np.degrees(np.abs(log.theta_rad))
    band = (a > 12.0) & (a <= 15.0)
    prob = log.crash_prob
    assert np.all(np.isfinite(prob[:, upd]) == band[:, upd])
    assert band[:, upd].sum() > 10
    vals = prob[np.isfinite(prob)]
    assert np.all((vals >= 0) & (vals <= 1))
    # Evaluated values are the predictor on the engine's window, rebuilt here from the log:
    # sample k holds (θ_k, ω_k, d_{k−1}); 50 samples 4 steps apart, newest = the current step.
    b, n = next((b, n) for b, n in zip(*np.nonzero(band & upd[None, :]))
                if n >= 200 and not log.reset[b, n - 199:n + 1].any())
    k = n - 4 * np.arange(49, -1, -1)
    w = np.stack([log.theta_rad[b, k], log.omega_rad_s[b, k], log.d[b, k - 1], np.zeros(50)], -1)[None]
    assert prob[b, n] == pytest.approx(pred.act(w, np.array([b]))[0], abs=1e-6)

    always = simulate(p, trial, pilot, PDAssistant(), CrashGate(pred, evaluate="always"))
    assert np.all(np.isfinite(always.crash_prob))


def synthetic_frame(n_people=6, trials=2, duration_s=40.0, seed=0) -> pd.DataFrame:
    """MARS-like tidy frame from the engine: delayed PD pilots that crash now and then (50 Hz
    rows; each crash logged as one phase-4 row followed by 0.2 s of phase-1 reset rows)."""
    parts = []
    p = physics.PhysicsParams()
    for i in range(n_people):
        pilot = PDPilot(delay_s=0.34 + 0.02 * i, noise_sd=0.25)
        log = simulate(p, TrialParams(n_trials=trials, duration_s=duration_s, seed=seed + i), pilot)
        for b in range(trials):
            rows = np.arange(0, log.n_steps, 4)
            th, om, d = log.theta_rad[b, rows], log.omega_rad_s[b, rows], log.d[b, rows]
            phase = np.full(len(rows), 3, dtype=np.int8)
            for c in np.flatnonzero(log.crash[b]):
                j = int(np.searchsorted(rows, c + 1))
                if j < len(rows):
                    phase[j] = 4
                    th[j] = math.copysign(math.radians(61.0), th[max(j - 1, 0)])
                    phase[j + 1:j + 11] = 1
            ppt = f"s{i}_P{i + 1}"
            parts.append(pd.DataFrame({
                "subject": ppt, "day": 1, "trial": b + 1, "trial_key": schema.mars_trial_key(1, ppt, b + 1),
                "phase": phase, "t_s": rows * p.dt_s, "theta_rad": th, "omega_rad_s": om, "d": d}))
    return pd.concat(parts, ignore_index=True)


def test_tiny_training_run_end_to_end(tmp_path, store):
    from vip.data import loaders
    from vip.training import crash

    frame = synthetic_frame()
    path = loaders.write(frame, tmp_path / "data_all.csv", "mars")
    model_cfg = OmegaConf.load("conf/model/crash/gru.yaml")
    model_cfg.profiles.quick = {"windows_per_epoch": 512, "max_epochs": 2, "patience": 1, "max_minutes": None,
                                "max_val_windows": 300, "max_test_windows": 600, "max_prevention_crashes": 20}
    model_cfg.optim.batch_size = 128
    cfg = OmegaConf.create({"model": model_cfg, "profile": "quick", "seed": 0,
                            "data": {"mars": {"path": str(path)}}})
    crash.validate(cfg)
    with mlflow.start_run(experiment_id=store) as run:
        result = crash.trainer(cfg)
    assert 0.0 <= result["roc_auc"] <= 1.0
    client = mlflow.tracking.MlflowClient()
    logged = client.get_run(run.info.run_id).data.metrics
    for key in ("test_roc_auc", "test_precision_at_recall_0.95", "test_fpr_at_threshold",
                "test_prevention_share_0ms", "test_prevention_share_400ms"):
        assert key in logged
    arts = {a.path for a in client.list_artifacts(run.info.run_id, "evaluation")}
    assert {"evaluation/roc_curve.png", "evaluation/reliability.png", "evaluation/precision_at_recall.csv"} <= arts
    assert str(client.get_model_version_by_alias("vip-crash-gru", "quick").version) == str(result["model_version"])
    pred = gru_crash_predictor("models:/vip-crash-gru@quick")
    assert pred.act(np.zeros((2, 50, 4)), np.arange(2)).shape == (2,)


def test_validate_names_the_field(tmp_path):
    from vip.config import ConfigError
    from vip.training import crash

    model_cfg = OmegaConf.load("conf/model/crash/gru.yaml")
    cfg = OmegaConf.create({"model": model_cfg, "profile": "quick", "seed": 0,
                            "data": {"mars": {"path": str(tmp_path / "missing.csv")}}})
    with pytest.raises(ConfigError, match=r"^data.mars.path=.*python -m vip.data.generate"):
        crash.validate(cfg)
    cfg.model.window.horizon_s = -1
    with pytest.raises(ConfigError, match=r"^model.window.horizon_s=-1"):
        crash.validate(cfg)
