"""DL regressors: input contract, normalisation inside the module, names; a tiny training run."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import torch

from vip.data.schema import mars_trial_key
from vip.models.dl_common import FEATURES
from vip.models.mlp import MLPRegressor
from vip.models.recurrent import RecurrentRegressor, build
from vip.training import dl

torch.set_num_threads(1)


@pytest.mark.parametrize("arch", ["mlp", "rnn", "lstm", "gru"])
def test_shapes_and_window_length(arch):
    torch.manual_seed(0)
    m = build(arch, window_s=0.2, sample_rate_hz=50.0)
    assert m.n_steps == 11 and m.arch == arch
    y = m(torch.randn(7, 11, 3))
    assert y.shape == (7,)
    with pytest.raises(ValueError, match=r"expected input \(B, 11, 3\)"):
        m(torch.randn(7, 10, 3))


def test_study_architecture_defaults():
    lstm = RecurrentRegressor("lstm")
    assert lstm.lstm.num_layers == 4 and lstm.lstm.hidden_size == 100 and lstm.lstm.input_size == 3
    assert [b[0].out_features for b in lstm.hidden_layers] == [100, 100, 100]
    assert isinstance(lstm.hidden_layers[0][2], torch.nn.Dropout)
    mlp = MLPRegressor(window_s=0.0)
    assert mlp.hidden_layers[0][0].in_features == 3 and isinstance(mlp.hidden_layers[0][1], torch.nn.Tanh)
    assert "lstm.weight_ih_l0" in lstm.state_dict() and "output_layer.weight" in mlp.state_dict()


def test_normalisation_lives_in_the_module():
    torch.manual_seed(0)
    m = MLPRegressor(window_s=0.0, residual=False).eval()
    m.fit_normalization([0.1, -0.2, 0.05], [0.3, 0.0, 0.25], 0.01, 0.2)
    sd = m.state_dict()
    assert torch.allclose(sd["x_std"], torch.tensor([0.3, 1.0, 0.25]))  # SD 0 → 1
    x = torch.randn(5, 1, 3)
    z = (x - torch.tensor([0.1, -0.2, 0.05])) / torch.tensor([0.3, 1.0, 0.25])
    expected = m.core(z)[:, 0] * 0.2 + 0.01
    assert torch.allclose(m(x), expected)
    m.residual = True  # the core predicts the change from the newest deflection
    assert torch.allclose(m(x), expected + x[:, -1, 2])
    assert torch.allclose(m.normalize_target(m(x), x), m.core(z)[:, 0])
    assert FEATURES == ("theta_rad", "omega_rad_s", "d")


@pytest.mark.parametrize("arch", ["mlp", "gru"])
def test_mixture_head_keeps_pulses_apart_that_a_point_head_averages(arch):
    """Next deflection = ±0.8 with equal odds whatever the input (a pulse that may go either
    way): the point regressor learns ≈ 0, the mixture keeps both modes and its samples land on
    them — the reason twins sample (vip.models.dl_common)."""
    torch.manual_seed(0)
    g = torch.Generator().manual_seed(1)
    x = torch.randn(8000, 1, 3, generator=g) * 0.1
    t = torch.where(torch.rand(8000, generator=g) < 0.5, -0.8, 0.8) + 0.02 * torch.randn(8000, generator=g)
    fits = {}
    for head in ("point", "mixture"):
        m = build(arch, window_s=0.0, sample_rate_hz=50.0, residual=False, head=head, n_components=3,
                  **({"hidden_size": 16, "num_layers": 1, "fc": [16]} if arch != "mlp" else {"hidden": [16]}))
        m.fit_normalization([0, 0, 0], [0.1, 0.1, 0.1], 0.0, 0.8)
        opt = torch.optim.Adam(m.parameters(), lr=1e-2)
        for _ in range(300 if arch == "mlp" else 800):
            b = torch.randint(0, 8000, (256,), generator=g)
            opt.zero_grad()
            m.loss(x[b], t[b]).backward()
            opt.step()
        fits[head] = m.eval()
    with torch.no_grad():
        xs = x[:1000]
        assert fits["point"](xs).abs().mean() < 0.2            # the average of the two futures
        assert fits["mixture"](xs).abs().mean() < 0.2          # its mean is that average too
        u, z = torch.rand(1000, generator=g), torch.randn(1000, generator=g)
        y = fits["mixture"].sample(xs, u, z)
        y_point = fits["point"].sample(xs, u, z)
    assert (y.abs() - 0.8).abs().median() < 0.1                  # draws sit on the modes
    assert 0.35 < (y > 0).float().mean() < 0.65                  # both of them
    assert torch.equal(y_point, fits["point"](xs))               # a point head has nothing to sample
    assert torch.equal(y, fits["mixture"].sample(xs, u, z))      # given randomness → same draw


def test_mixture_head_validation_and_description():
    m = build("mlp", window_s=0.0, head="mixture", n_components=4)
    assert m.n_outputs == 12 and m.describe()["head"] == "mixture" and m.describe()["n_components"] == 4
    with pytest.raises(ValueError, match="head='gauss'"):
        build("mlp", window_s=0.0, head="gauss")


def test_registered_names_and_commands():
    assert dl.registered_name("lstm", "good", 0.2) == "vip-dl-lstm-good-w0.2-mars"
    assert dl.registered_name("gru", "med", 0.3, 0.1) == "vip-dl-gru-med-w0.3f0.1-mars"
    assert dl.registered_name("mlp", "good_med_bad", 0.0) == "vip-dl-mlp-good_med_bad-w0-mars"
    assert dl.registered_name("lstm", "good", 0.2, source="vip", variant="assistant") == \
        "vip-dl-lstm-good-w0.2-vip-assistant"
    for args in [("gru", "med", 0.3, 0.1, "mars", ""), ("mlp", "bad", 0.5, 0.0, "vip", ""),
                 ("lstm", "good", 0.2, 0.0, "mars", "assistant")]:
        p = dl.parse_registered_name(dl.registered_name(*args))
        assert (p["arch"], p["subset"], p["window_s"], p["future_s"], p["source"], p["variant"]) == args
    assert dl.command_for("vip-dl-gru-med-w0.3f0.1-mars") == \
        "python -m vip.train model=dl/gru model.subset=med model.window_s=0.3 model.future_s=0.1"
    assert dl.command_for("something-else") is None


def policy_frame(n_people: int = 4, trials: int = 4, n: int = 300, seed: int = 0) -> pd.DataFrame:
    """Trials of a noisy PD law d = −(0.8 θ + 0.3 ω) on smooth oscillations (tidy frame)."""
    rng = np.random.default_rng(seed)
    rows = []
    for p in range(n_people):
        for t in range(1, trials + 1):
            t_s = np.arange(n) / 50.0
            amp, freq, phase = rng.uniform(0.05, 0.3), rng.uniform(0.3, 1.0), rng.uniform(0, 2 * np.pi)
            theta = amp * np.sin(2 * np.pi * freq * t_s + phase)
            omega = amp * 2 * np.pi * freq * np.cos(2 * np.pi * freq * t_s + phase)
            d = np.clip(-(0.8 * theta + 0.3 * omega) + rng.normal(0, 0.01, n), -1, 1)
            rows.append(pd.DataFrame({"subject": f"xx_P{p}", "day": 1, "trial": t, "trial_key": mars_trial_key(1, f"xx_P{p}", t),
                                      "phase": 3, "t_s": np.arange(n) / 50.0, "theta_rad": theta,
                                      "omega_rad_s": omega, "d": d,
                                      "proficiency": ["Good", "Medium", "Bad", "Good"][p % 4]}))
    f = pd.concat(rows, ignore_index=True)
    f["subject"] = f["subject"].astype("category")
    return f


def test_fit_learns_and_early_stops():
    from vip.training import dl_dataset as dd

    torch.manual_seed(0)
    f = policy_frame()
    splits, rate = dd.make_splits(f, dd.DatasetSpec(window_s=0.0, subset="good_med_bad"))
    m = build("mlp", window_s=0.0, sample_rate_hz=rate)
    m.fit_normalization(*dd.input_statistics(splits["train"], residual=m.residual))
    before = dl._errors(m, splits["test"], np.arange(len(splits["test"])))[0]
    budget = {"samples_per_epoch": 3000, "max_epochs": 12, "patience": 3, "batch_size": 30,
              "eval_samples": 500, "test_samples": 1000}
    out = dl.fit(m, splits, budget, lr=1e-3, seed=0, progress=False)
    after = dl._errors(m, splits["test"], np.arange(len(splits["test"])))[0]
    test = splits["test"]
    hold_last = float(np.mean(np.abs(test.windows()[:, -1, 2] - test.targets)))
    assert after < before and after < 0.7 * hold_last
    assert out["epochs_run"] <= 12 and out["best_epoch"] >= 0
