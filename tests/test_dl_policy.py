"""The DL policy adapter in the engine: window alignment, registry round trip, missing models."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from vip.models.recurrent import build
from vip.policies.dl import DLPolicy, dl_policy
from vip.sim.engine import TrialParams, simulate
from vip.sim.physics import PhysicsParams

torch.set_num_threads(1)
TOLERANCE = 0.35  # the pilot selection's acceptance of a twin in these examples (±35 %)


class RecordingDLPolicy(DLPolicy):
    """The real adapter, keeping a copy of every window it turns into network input."""

    def reset(self, n_trials, rngs):
        super().reset(n_trials, rngs)
        self.seen = []

    def act(self, window, rows):
        self.seen.append(window.copy())
        return super().act(window, rows)


def batch(fly_one):
    """A selection's batched flight function from a one-flight stand-in."""
    return lambda pairs: [fly_one(r, s) for r, s in pairs]


def lstm_50hz(seed: int = 0):
    torch.manual_seed(seed)
    m = build("lstm", window_s=0.2, sample_rate_hz=50.0).eval()
    m.fit_normalization([0.0, 0.0, 0.0], [0.2, 0.5, 0.3], 0.0, 0.3)
    return m


def test_engine_hands_a_50hz_02s_model_its_11_past_samples_with_omega_in_its_own_column():
    pol = RecordingDLPolicy(lstm_50hz(), name="probe")
    assert (pol.sample_rate_hz, pol.window_samples) == (50.0, 11)
    log = simulate(PhysicsParams(), TrialParams(n_trials=2, duration_s=2.0, seed=4), pol)
    assert len(pol.seen) == log.n_steps // 4  # a 50-Hz policy acts on every 4th 5-ms step
    checked = 0
    for k, w in enumerate(pol.seen):
        n = 4 * k
        assert w.shape == (2, 11, 4)
        steps = n - 4 * np.arange(10, -1, -1)  # oldest → newest, 20 ms apart, newest = now
        for b in range(2):
            since_reset = np.flatnonzero(log.reset[b, : n + 1])
            if steps[0] < since_reset[-1] or steps[0] < 0:
                continue  # window reaches before a reset: the engine pads it with the reset state
            assert np.array_equal(w[b, :, 0], log.theta_rad[b, steps])
            assert np.array_equal(w[b, :, 1], log.omega_rad_s[b, steps])    # ω, not θ again
            # D = the deflection executed on the step that led to the sample (0 at a reset state)
            d_before = np.where(log.reset[b, steps], 0.0, log.d[b, np.maximum(steps - 1, 0)])
            assert np.array_equal(w[b, :, 2], d_before)
            checked += 1
    assert checked > 20
    # the network input is exactly [θ, ω, d] of those samples
    x = np.ascontiguousarray(pol.seen[-1][:, :, [0, 1, 2]], dtype=np.float32)
    with torch.no_grad():
        direct = pol.module(torch.from_numpy(x)).numpy().astype(np.float64)
    assert np.array_equal(direct, pol.act(pol.seen[-1], np.arange(2)))
    assert not np.allclose(pol.seen[-1][:, :, 0], pol.seen[-1][:, :, 1])


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    from vip import tracking

    root = tmp_path_factory.mktemp("mlflow")
    exp = tracking.prepare_store({"uri": f"sqlite:///{root}/mlflow.db", "artifact_root": str(root / "art"),
                                  "experiment": "test"})
    return exp


def test_save_register_load_act_is_bit_identical(store):
    import mlflow

    from vip import registry

    module = lstm_50hz(seed=3)
    rng = np.random.default_rng(0)
    window = np.concatenate([rng.normal(0, 0.2, (5, 11, 3)), np.zeros((5, 11, 1))], axis=2)
    before = DLPolicy(module, "before").act(window, np.arange(5))
    with mlflow.start_run(experiment_id=store):
        mv = registry.log_torch(module, "vip-dl-lstm-good-w0.2-mars")
    registry.set_alias(mv.name, "good_mars", mv.version)
    pol = dl_policy("models:/vip-dl-lstm-good-w0.2-mars@good_mars", name="loaded")
    assert type(pol.module) is type(module) and pol.module is not module
    assert np.array_equal(before, pol.act(window, np.arange(5)))
    phys, trial = PhysicsParams(), TrialParams(n_trials=2, duration_s=1.0, seed=1)
    a = simulate(phys, trial, DLPolicy(module, "a"))
    b = simulate(phys, trial, pol)
    assert np.array_equal(a.d, b.d) and np.array_equal(a.theta_rad, b.theta_rad)


def test_a_sampling_twin_draws_from_each_trials_own_generator():
    """Stochastic twin: equal seeds → equal actions; a trial's actions do not depend on which
    other trials share its batch; the mean policy is deterministic and draws nothing."""
    torch.manual_seed(0)
    m = build("mlp", window_s=0.2, sample_rate_hz=50.0, head="mixture", n_components=3).eval()
    m.fit_normalization([0.0, 0.0, 0.0], [0.2, 0.5, 0.3], 0.0, 0.3)
    rng = np.random.default_rng(0)
    window = np.concatenate([rng.normal(0, 0.2, (4, 11, 3)), np.zeros((4, 11, 1))], axis=2)

    def actions(rows, seed, stochastic=True, steps=300):
        pol = DLPolicy(m, "twin", stochastic=stochastic)
        pol.reset(4, [np.random.default_rng([seed, r]) for r in range(4)])
        return np.stack([pol.act(window[rows], rows) for _ in range(steps)])

    all_rows = actions(np.arange(4), seed=1)
    assert np.array_equal(all_rows, actions(np.arange(4), seed=1))
    # batch-independent, up to the last float32 bit a batch size can change
    assert np.allclose(all_rows[:, [1, 3]], actions(np.array([1, 3]), seed=1), atol=1e-6, rtol=0)
    assert not np.array_equal(all_rows, actions(np.arange(4), seed=2))
    assert all_rows.std(axis=0).min() > 0.01   # the same window gives different draws over time
    mean = actions(np.arange(4), seed=1, stochastic=False, steps=3)
    assert np.array_equal(mean[0], mean[2])
    with torch.no_grad():
        expected = m(torch.from_numpy(np.ascontiguousarray(window[:, :, :3], dtype=np.float32))).numpy()
    assert np.allclose(mean[0], expected)


def test_unregistered_model_fails_at_once_with_the_train_command(store):
    from vip.config import build_policy
    from vip.registry import ModelNotRegistered

    with pytest.raises(ModelNotRegistered) as e:
        build_policy({"_target_": "vip.policies.dl.dl_policy", "name": "gru_m",
                      "model": "models:/vip-dl-gru-med-w0.3f0.1-mars"}, "assistant")
    assert ("python -m vip.train model=dl/gru model.subset=med model.window_s=0.3 model.future_s=0.1"
            in str(e.value))
    with pytest.raises(ModelNotRegistered, match="python -m vip.select_pilots"):
        dl_policy("models:/vip-twin-bad-vip@bad_vip")


def test_tiny_training_run_through_vip_train(store, tmp_path, monkeypatch):
    """Compose `python -m vip.train model=dl/mlp ...` and run it on a small MARS-format file; a
    rerun skips it, unless the model was stored in another format (as pickled models were)."""
    import sys

    from hydra import compose, initialize_config_dir

    from vip import registry
    from vip.config import CONF_DIR
    from vip.training import job as train
    from vip.data import loaders

    sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
    from test_dl_models import policy_frame

    frame = policy_frame(n_people=3, trials=3, n=200)
    loaders.write(frame, tmp_path / "data_all.csv", "mars")
    loaders.write_proficiency({f"xx_P{p}": ["Good", "Medium", "Bad"][p % 3] for p in range(3)},
                              tmp_path / "prof.csv")
    import mlflow

    uri = mlflow.get_tracking_uri()
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose(config_name="train", overrides=[
            "model=dl/mlp", "model.subset=good_med_bad", "model.window_s=0.1", "model.progress=false",
            f"data.mars.path={tmp_path / 'data_all.csv'}", f"data.mars.proficiency_path={tmp_path / 'prof.csv'}",
            f"tracking.uri={uri}", "tracking.experiment=test",
            "model.budget.quick.samples_per_epoch=500", "model.budget.quick.max_epochs=2"])
    out = train.train(cfg)
    assert out["registered_name"] == "vip-dl-mlp-good_med_bad-w0.1-mars"
    assert np.isfinite(out["test_mae"]) and out["epochs_run"] >= 1
    pol = dl_policy("models:/vip-dl-mlp-good_med_bad-w0.1-mars")
    assert pol.window_samples == 6 and pol.sample_rate_hz == 50.0
    mv = registry.resolve("models:/vip-dl-mlp-good_med_bad-w0.1-mars@quick")  # the profile's alias, as configs name it
    assert str(mv.version) == out["version"]
    assert mv.tags["train_command"].startswith("python -m vip.train model=dl/mlp model.subset=good_med_bad")
    assert mv.description.startswith("MLP network on MARS Good+Medium+Bad human data (0.1-s window, 50 Hz")
    client = mlflow.MlflowClient()
    assert client.get_run(mv.run_id).info.run_name == "vip-dl-mlp-good_med_bad-w0.1-mars"
    assert "skipped" in train.train(cfg)
    # a version registered before the trainer set the alias gets it when its training is skipped
    client.delete_registered_model_alias(mv.name, "quick")
    assert "skipped" in train.train(cfg)
    assert str(registry.resolve(f"models:/{mv.name}@quick").version) == str(mv.version)
    monkeypatch.setattr("vip.models.store.FORMAT", 0)  # the run above stands for an older format
    again = train.train(cfg)
    assert "skipped" not in again and int(again["version"]) == int(mv.version) + 1


def test_pilot_selection_labels_clusters_by_the_papers_rule_and_picks_matching_subsets():
    import pandas as pd

    from vip.solo_flights import FEATURES
    from vip.twins import choose
    from vip.twins.fidelity import GROUPS

    rng = np.random.default_rng(0)
    level = {"good": 0.0, "med": 1.0, "bad": 2.0}
    rows = []
    for group, x in level.items():
        for arch, subset in [("lstm", "good"), ("gru", "med"), ("mlp", "bad")]:
            # cluster by behaviour `group`; the model's training subset varies inside each cluster
            f = {k: 10 + 10 * x + rng.normal(0, 0.3) for k in FEATURES}
            f["mean_abs_d"] = 0.1 + 0.2 * x + rng.normal(0, 0.005)
            rows.append({"name": f"{arch}-{subset}-{group}", "arch": arch, "subset": subset, **f})
    table = pd.DataFrame(rows)
    out, choice = choose.select(table, references={}, tolerance=TOLERANCE)
    assert (out["cluster"] == out["name"].str.split("-").str[2]).all()
    for g in GROUPS:
        r = out.loc[choice[g].index]
        assert r["cluster"] == g and r["subset"] == g and not choice[g].fallback
    # no Bad-subset model in the Bad cluster → the nearest Bad-subset model elsewhere, flagged
    out, choice = choose.select(table[~((table["subset"] == "bad") & table["name"].str.endswith("bad"))], {},
                                tolerance=TOLERANCE)
    assert choice["bad"].fallback and out.loc[choice["bad"].index, "subset"] == "bad"


def test_exemplar_is_the_candidate_with_the_smallest_fidelity_error_and_confirmation_reranks():
    import pandas as pd

    from vip.twins import choose
    from vip.twins.fidelity import fidelity_error
    from vip.twins.fit import best_spread

    people = pd.Series({"crashes": 10.0, "pct_destab": 20.0, "mean_abs_theta_deg": 15.0, "rms_omega_deg_s": 60.0,
                        "sd_theta_deg": 18.0, "mean_abs_omega_deg_s": 45.0, "sd_omega_deg_s": 55.0, "mean_abs_d": 0.3})
    assert fidelity_error(people, people) == 0.0
    assert fidelity_error({**people, "crashes": 14.0}, people) == pytest.approx(0.4)  # the worst metric counts

    def model(name, subset, scale, **over):
        return {"name": name, "arch": "mlp", "subset": subset, **(people * scale).to_dict(), **over}

    rows = [model("hover-good", "good", 0.2), model("near-good", "good", 1.0, crashes=12.0),
            model("far-good", "good", 1.0, crashes=15.0),
            model("med-1", "med", 1.6), model("med-2", "med", 1.7), model("bad-1", "bad", 3.0), model("bad-2", "bad", 3.1)]
    table = pd.DataFrame(rows)
    refs = {"good": people, "med": people * 1.6, "bad": people * 3.0}
    out, choice = choose.select(table, refs, tolerance=TOLERANCE)
    # k-means puts the hovering model alone in the Good cluster; it is 80 % off, the Good-subset
    # model with 20 % error sits elsewhere → the search widens and says so
    assert out.loc[out["name"] == "hover-good", "cluster"].item() == "good"
    assert out.loc[choice["good"].index, "name"] == "near-good" and choice["good"].outside_cluster
    assert [out.loc[i, "name"] for i in choice["good"].ranked][:2] == ["near-good", "far-good"]
    # confirmation flights on more trials overturn a lucky short flight
    flights = {"near-good": {**people, "crashes": 16.0}, "far-good": {**people, "crashes": 11.0}}
    choose.confirm(out, {"good": choice["good"]}, {"good": people},
                   batch(lambda r, s: flights.get(r["name"], dict(people * 0.2))), top=2, spreads=(1.0,),
                   tolerance=TOLERANCE)
    assert out.loc[choice["good"].index, "name"] == "far-good" and choice["good"].spread == 1.0
    assert choice["good"].confirmed[(choice["good"].index, 1.0)]["error"] == pytest.approx(0.1)
    # each candidate at each spread: a narrower spread that crashes as the people do wins
    by_spread = {1.0: {**people, "crashes": 20.0}, 0.5: {**people, "crashes": 10.5}}
    choose.confirm(out, {"good": choice["good"]}, {"good": people},
                   batch(lambda r, s: by_spread[s] if r["name"] == "near-good" else {**people, "crashes": 30.0}),
                   top=2, spreads=(1.0, 0.5), tolerance=TOLERANCE)
    assert out.loc[choice["good"].index, "name"] == "near-good" and choice["good"].spread == 0.5
    assert len(choice["good"].confirmed) == 4
    assert best_spread(lambda spreads: [by_spread[s] for s in spreads], people, (1.0, 0.5))[0] == 0.5


def test_warm_start_continues_from_a_registered_model_of_the_same_shape(store):
    import mlflow

    from vip import registry
    from vip.training.dl import warm_start

    torch.manual_seed(0)
    base = build("mlp", window_s=0.2, sample_rate_hz=50.0, head="mixture", subset="med", source="mars")
    base.fit_normalization([0.1, 0.2, 0.3], [1.0, 2.0, 3.0], 0.0, 0.5)
    with mlflow.start_run(experiment_id=store):
        mv = registry.log_torch(base, "vip-dl-mlp-med-w0.2-mars")
    fresh = build("mlp", window_s=0.2, sample_rate_hz=50.0, head="mixture", subset="med", source="vip")
    m = warm_start(fresh, f"models:/{mv.name}/{mv.version}")
    assert m.source == "vip" and torch.equal(m.x_std, base.x_std)          # its own units kept
    assert all(torch.equal(a, b) for a, b in zip(m.parameters(), base.parameters()))
    with pytest.raises(ValueError, match="its sample_rate_hz is 50.0, the config asks for 200.0"):
        warm_start(build("mlp", window_s=0.2, sample_rate_hz=200.0, head="mixture"), f"models:/{mv.name}/{mv.version}")


def test_a_narrower_spread_narrows_a_twins_draws():
    torch.manual_seed(0)
    m = build("mlp", window_s=0.0, sample_rate_hz=50.0, head="mixture", n_components=1).eval()
    x = torch.zeros(2000, 1, 3)
    u, z = torch.rand(2000), torch.randn(2000)
    with torch.no_grad():
        wide, narrow, none = (m.sample(x, u, z, s) for s in (1.0, 0.5, 0.0))
    assert float(narrow.std()) == pytest.approx(0.5 * float(wide.std()), rel=1e-4) and float(none.std()) < 1e-6
    with pytest.raises(ValueError, match="spread=-1"):
        DLPolicy(m, "twin", stochastic=True, spread=-1)


def test_confirmation_looks_outside_the_cluster_when_no_cluster_member_passes():
    import pandas as pd

    from vip.solo_flights import FEATURES
    from vip.twins.choose import Choice, confirm

    people = pd.Series({k: 10.0 for k in FEATURES})
    table = pd.DataFrame([{"name": n} for n in ("hover", "near", "far")])
    ch = Choice(index=0, reference="synthetic people", ranked=[0], matching=[1, 2, 0], in_cluster=frozenset({0}))
    feats = {"hover": people * 0.2, "near": people * 1.1, "far": people * 2.0}
    fly = batch(lambda r, s: feats[r["name"]])
    confirm(table, {"good": ch}, {"good": people}, fly, top=1, spreads=(1.0,), tolerance=TOLERANCE)
    assert ch.index == 1 and ch.outside_cluster and set(k[0] for k in ch.confirmed) == {0, 1}
    # the cluster member passes: nobody else flies
    ch = Choice(index=1, reference="synthetic people", ranked=[1], matching=[1, 2], in_cluster=frozenset({1}))
    confirm(table, {"good": ch}, {"good": people}, fly, top=1, spreads=(1.0,), tolerance=TOLERANCE)
    assert ch.index == 1 and not ch.outside_cluster and set(k[0] for k in ch.confirmed) == {1}


def test_a_moved_twin_alias_or_a_new_spread_changes_the_cells_resume_key_and_a_card_chosen_again_restores_it(store):
    import mlflow
    from mlflow.tracking import MlflowClient

    from vip import registry, tracking
    from vip.cells import semantic_config
    from vip.twins.fit import point_role

    with mlflow.start_run(experiment_id=store):
        a = registry.log_torch(lstm_50hz(seed=5), "vip-dl-lstm-good-w0.2-mars")
        b = registry.log_torch(lstm_50hz(seed=6), "vip-dl-lstm-good-w0.2-mars")
    c = {"physics": {}, "trial": {}, "assistant": {"name": "none"}, "crash_predictor": {"name": "none"},
         "pilot": {"name": "good_mars", "model": "models:/vip-twin-good-mars@good_mars", "stochastic": True}}

    def key():
        return tracking.resume_key(semantic_config(c))

    point_role("vip-twin-good-mars", "good_mars", a, spread=1.0)
    k1 = key()
    assert key() == k1
    point_role("vip-twin-good-mars", "good_mars", a, spread=0.5)
    k2 = key()
    point_role("vip-twin-good-mars", "good_mars", b, spread=0.5)
    k3 = key()
    assert len({k1, k2, k3}) == 3
    # a selection that chooses a card again reuses its role version: the cells' keys come back
    versions = len(MlflowClient().search_model_versions("name = 'vip-twin-good-mars'"))
    point_role("vip-twin-good-mars", "good_mars", a, spread=1.0)
    assert key() == k1
    point_role("vip-twin-good-mars", "good_mars", b, spread=0.5)
    assert key() == k3
    assert len(MlflowClient().search_model_versions("name = 'vip-twin-good-mars'")) == versions == 3


def test_selection_report_lists_every_vip_twin_spread_flight_and_marks_the_chosen_one(tmp_path):
    import pandas as pd

    from vip.solo_flights import FEATURES
    from vip.twins.choose import Choice
    from vip.twins.fidelity import GROUPS
    from vip.twins.fit import Trained
    from vip.twins.summary import Summary, write_report

    feats = {k: 1.0 for k in FEATURES}
    table = pd.DataFrame([{"name": f"vip-dl-mlp-{g}-w0.2-mars", "label": f"MLP-{g[0].upper()}-0.2", "cluster": g,
                           "subset": g, "version": "1", "test_mae": 0.1, **feats} for g in GROUPS])
    choice = {g: Choice(index=i, reference="synthetic people") for i, g in enumerate(GROUPS)}
    flights = {1.0: {**feats, "crashes": 9.0, "error": 0.4}, 0.75: {**feats, "crashes": 6.0, "error": 0.1}}
    trained = {"good_vip": Trained(registered_name="vip-dl-mlp-good-w0.2-vip", version="1", test_mae=0.05,
                                   time_fit_s=2.0, spread=0.75, spread_flights=flights,
                                   continued_from="vip-dl-mlp-good-w0.2-mars/1")}
    summary = Summary(physics="pyvip", n_trials=3, duration_s=30.0, seed=0, confirm_trials=10, tolerance=TOLERANCE,
                      time_fly_s=1.0, table=table, choice=choice, trained=trained)
    path = tmp_path / "pilot_selection.md"
    write_report(path, summary)
    rows = [line for line in path.read_text().splitlines() if line.startswith("| good_vip")]
    assert rows[0] == ("| good_vip | `vip-dl-mlp-good-w0.2-vip` v1 | `vip-dl-mlp-good-w0.2-mars/1` | 0.0500 | 2 |")
    assert rows[1:] == ["| good_vip | 1 | 40 % | 9 | 1.0 | 1.0 | 1.0 | 1.0 | 1.0 | 1.0 | 1.000 |",
                    "| good_vip **chosen** | 0.75 | 10 % | 6 | 1.0 | 1.0 | 1.0 | 1.0 | 1.0 | 1.0 | 1.000 |"]


def test_vip_twin_sources_start_with_the_mars_twin_then_follow_the_confirmed_errors():
    from vip.twins.choose import Choice
    from vip.twins.fit import vip_twin_sources

    ch = Choice(index=4, reference="synthetic people",
                confirmed={(4, 1.0): {"error": 0.3}, (7, 1.0): {"error": 0.9}, (7, 0.5): {"error": 0.2},
                           (2, 1.0): {"error": 0.5}, (4, 0.5): {"error": 0.1}})
    assert vip_twin_sources(ch) == [4, 7, 2]
    assert vip_twin_sources(Choice(index=3, reference="synthetic people")) == [3]


def test_a_vip_twin_that_misses_its_people_is_replaced_by_the_next_candidates_warm_start():
    from vip.twins.fit import Trained, pick_vip_twin

    errors = {"a": 0.85, "b": 0.20, "c": 0.05}
    fitted = []

    def fit_and_fly(src):
        fitted.append(src)
        return Trained(f"vip-dl-mlp-good-w0.2-vip-{src}", "1", 0.1, 1.0, continued_from=src, error=errors[src])

    best, tried = pick_vip_twin(["a", "b", "c"], fit_and_fly, tries=3, tolerance=TOLERANCE)
    assert best.continued_from == "b" and fitted == ["a", "b"]  # stops at the first one within ±35 %
    fitted.clear()
    errors.update(b=0.6, c=0.7)
    best, tried = pick_vip_twin(["a", "b", "c"], fit_and_fly, tries=2, tolerance=TOLERANCE)
    assert best.continued_from == "b" and fitted == ["a", "b"]  # none passes: the nearest of the tries
    fitted.clear()
    best, _ = pick_vip_twin(["c", "a"], fit_and_fly, tries=3, tolerance=TOLERANCE)
    assert fitted == ["c", "a"] and best.continued_from == "c"


def test_solo_flights_give_the_same_numbers_in_one_process_or_two():
    from vip.solo_flights import SoloFlights

    torch.manual_seed(0)
    m = build("mlp", window_s=0.2, sample_rate_hz=50.0, head="mixture", n_components=2).eval()
    m.fit_normalization([0.0, 0.0, 0.0], [0.2, 0.5, 0.3], 0.0, 0.3)
    jobs = [(m, "twin", 1.0), (m, "twin", 0.5), (lstm_50hz(), "lstm", 1.0)]
    physics = PhysicsParams()
    one = SoloFlights(physics, 2, 3.0, 7, n_jobs=1).twins(jobs)
    two = SoloFlights(physics, 2, 3.0, 7, n_jobs=2).twins(jobs)
    assert one == two and one[0] != one[1]


def test_a_selection_flies_its_twins_on_the_cells_runtime(tmp_path, monkeypatch):
    """The pilot selection's `inference` is the cells' section (conf/inference/default.yaml), and
    its solo flights evaluate a twin through it — ONNX Runtime, exported into the export cache —
    giving the numbers of the twin flown on that runtime directly, as a vip.run cell flies it."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from vip.config import CONF_DIR, inference_settings
    from vip.solo_flights import SoloFlights, fly

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cells = OmegaConf.to_container(compose(config_name="config").inference)
        selection = OmegaConf.to_container(compose(config_name="select_pilots").inference)
    assert selection == cells and cells["runtime"] == "auto" and cells["auto"]["lstm"] == "onnx"
    settings = inference_settings(selection)
    cache = tmp_path / "onnx"
    monkeypatch.setenv("VIP_ONNX_CACHE", str(cache))
    torch.manual_seed(0)
    m = build("lstm", window_s=0.2, sample_rate_hz=50.0, head="mixture", n_components=2).eval()
    m.fit_normalization([0.0, 0.0, 0.0], [0.2, 0.5, 0.3], 0.0, 0.3)
    physics = PhysicsParams()
    on_torch = SoloFlights(physics, 2, 3.0, 7).twins([(m, "twin", 0.75)])
    assert not cache.exists() or not any(cache.rglob("*.onnx"))  # torch eager: nothing exported
    flown = SoloFlights(physics, 2, 3.0, 7, inference=settings).twins([(m, "twin", 0.75)])
    assert any(cache.rglob("*.onnx"))  # the flight exported the twin's draw for ONNX Runtime
    twin = DLPolicy(m, "twin", stochastic=True, spread=0.75)
    twin.use_runtime(settings)
    assert twin.net.runtime == "onnx"
    assert flown == [fly(twin, physics, 2, 3.0, 7)]
    assert flown[0].keys() == on_torch[0].keys()


def test_a_selections_twins_flown_in_one_engine_loop_get_the_numbers_each_gets_alone(tmp_path, monkeypatch):
    """SoloFlights flies all the twins of a worker in one loop (`fly_twins`): every twin — two
    architectures, one network at two spreads, ONNX Runtime and torch — gets exactly the features
    of its own flight, in the jobs' order, with one worker or two."""
    from vip.config import CONF_DIR, inference_settings
    from vip.solo_flights import SoloFlights, fly
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        settings = inference_settings(OmegaConf.to_container(compose(config_name="config").inference))
    monkeypatch.setenv("VIP_ONNX_CACHE", str(tmp_path / "onnx"))
    torch.manual_seed(1)
    lstm = build("lstm", window_s=0.2, sample_rate_hz=50.0, head="mixture", n_components=2).eval()
    lstm.fit_normalization([0.0, 0.0, 0.0], [0.2, 0.5, 0.3], 0.0, 0.3)
    mlp = build("mlp", window_s=0.1, sample_rate_hz=50.0, head="mixture", n_components=1).eval()
    mlp.fit_normalization([0.0, 0.0, 0.0], [0.2, 0.5, 0.3], 0.0, 0.3)
    jobs = [(lstm, "a", 1.0), (mlp, "b", 0.5), (lstm, "c", 0.5), (mlp, "d", 1.0), (lstm, "e", 0.0)]
    physics = PhysicsParams()

    def alone(module, name, spread):
        twin = DLPolicy(module, name, stochastic=True, spread=spread)
        twin.use_runtime(settings)
        return fly(twin, physics, 3, 4.0, 5)

    want = [alone(*j) for j in jobs]
    assert len({f["crashes"] + f["mean_abs_d"] for f in want}) == len(jobs)  # five different flights
    assert SoloFlights(physics, 3, 4.0, 5, inference=settings).twins(jobs) == want
    assert SoloFlights(physics, 3, 4.0, 5, n_jobs=2, inference=settings).twins(jobs) == want
    assert SoloFlights(physics, 3, 4.0, 5, n_jobs=2).twins([]) == []


def test_repeated_windows_run_once_and_give_each_row_its_own_result():
    """Rows with equal windows (cells of one pilot before any suggestion) are evaluated once; a
    sampling twin still draws for every row, so each trial's generator advances as if alone."""
    m = lstm_50hz()
    rng = np.random.default_rng(3)
    distinct = np.concatenate([rng.normal(0, 0.2, (3, 11, 3)), np.zeros((3, 11, 1))], axis=2)
    window = distinct[[0, 1, 0, 2, 1, 0]]
    calls = []
    m.register_forward_hook(lambda mod, inp, out: calls.append(inp[0].shape[0]))
    pol = DLPolicy(m, "pilot")
    out = pol.act(window, np.arange(6))
    assert calls == [3]
    alone = np.concatenate([pol.act(window[i:i + 1], np.array([i])) for i in range(6)])
    assert np.allclose(out, alone, atol=1e-6, rtol=0)
    assert out[0] == out[2] == out[5] and out[1] == out[4]

    twin = build("mlp", window_s=0.2, sample_rate_hz=50.0, head="mixture", n_components=3).eval()
    twin.fit_normalization([0.0, 0.0, 0.0], [0.2, 0.5, 0.3], 0.0, 0.3)
    same_trial = lambda: [np.random.default_rng([7, r % 2]) for r in range(6)]  # noqa: E731  rows 0, 2, 4 share a trial
    pol = DLPolicy(twin, "twin", stochastic=True)
    pol.reset(6, same_trial())
    both = np.stack([pol.act(window, np.arange(6)) for _ in range(20)])
    ref = DLPolicy(twin, "twin", stochastic=True)
    ref.reset(6, same_trial())
    single = np.stack([np.concatenate([ref.act(window[i:i + 1], np.array([i])) for i in range(6)]) for _ in range(20)])
    assert np.allclose(both, single, atol=1e-6, rtol=0)
    assert np.array_equal(both[:, 0], both[:, 2])  # same trial, same window → the same draw and action
    assert not np.array_equal(both[:, 0], both[:, 1])
