"""Proficiency features and BGMM labels on a small generated population."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from vip.data import loaders, proficiency
from tests.test_data_generate import quick_cfg
from vip.data import generate


@pytest.fixture(scope="module")
def quick_frame(tmp_path_factory):
    out = tmp_path_factory.mktemp("prof")
    generate.generate(quick_cfg(out))
    frame = loaders.load(out / "mars" / "data_all.csv", proficiency_path=out / "mars" / "overall_proficiency.csv")
    return frame, loaders.load_proficiency(out / "mars" / "overall_proficiency.csv")


def test_features_are_finite_and_per_subject(quick_frame):
    frame, truth = quick_frame
    feats = proficiency.person_features(frame, rate_hz=50.0)
    assert list(feats.columns) == list(proficiency.FEATURES)
    assert set(feats.index) == set(truth.index)
    assert np.isfinite(feats.to_numpy()).all()
    assert (feats["d_short"] > 0).all()  # d_long may be negative: bounded sway plateaus


def test_diffusion_of_a_random_walk():
    """<Δx²> = 2·D·Δt for a random walk with step variance 2·D·dt."""
    rng = np.random.default_rng(0)
    rate, D = 50.0, 3.0
    x = np.cumsum(rng.normal(0.0, np.sqrt(2 * D / rate), 200_000))
    seg = np.zeros(x.size, int)
    assert proficiency.diffusion(x, seg, rate, proficiency.SHORT_S) == pytest.approx(D, rel=0.05)
    assert proficiency.diffusion(x, seg, rate, proficiency.LONG_S) == pytest.approx(D, rel=0.15)


def test_ari_is_one_for_the_same_split_and_less_for_another(quick_frame):
    _, truth = quick_frame
    renamed = truth.map({"Good": "Bad", "Medium": "Good", "Bad": "Medium"})   # same groups, other names
    assert proficiency.agreement(renamed, truth) == 1.0
    shuffled = pd.Series(np.roll(truth.to_numpy(), 1), index=truth.index)
    assert proficiency.agreement(shuffled, truth) < 1.0


@pytest.fixture(scope="module")
def population(tmp_path_factory):
    """All 34 MARS people, 4 × 30 s each (the quick size's 6 people are too few for a 3-component
    mixture: its labels there change with the seed); a token VIP file."""
    from hydra import compose, initialize_config_dir

    from tests.test_data_generate import CONF

    out = tmp_path_factory.mktemp("population")
    with initialize_config_dir(config_dir=CONF, version_base=None):
        cfg = compose("generate", overrides=[
            f"out_dir={out}", "sizes.full.mars.days=1", "sizes.full.mars.trials_per_day=4",
            "sizes.full.mars.duration_s=30.0", "sizes.full.vip.people={good: 1, medium: 1, bad: 1}",
            "sizes.full.vip.trials=1", "sizes.full.vip.duration_s=5.0"])
    generate.generate(cfg)
    return loaders.load(out / "mars" / "data_all.csv"), loaders.load_proficiency(out / "mars" / "overall_proficiency.csv")


def test_bgmm_labels_agree_with_the_generators_groups(population):
    """The labels come from behaviour alone and are compared with the groups the people were
    generated from (measured: ARI 0.82 for seeds 0-5, 32 of 34 people named as in the file)."""
    frame, truth = population
    pred = proficiency.label(proficiency.person_features(frame, rate_hz=50.0))
    truth = truth.reindex(pred.index)
    assert len(pred) == 34 and set(pred) == {"Good", "Medium", "Bad"}
    assert proficiency.agreement(pred, truth) >= 0.6
    assert (pred == truth).sum() >= 30                                  # the names follow severity too
    for name, members in truth.groupby(pred):
        assert members.value_counts().idxmax() == name


@pytest.mark.slow
def test_bgmm_recovers_the_true_groups_on_the_full_population(tmp_path):
    from tests.test_data_generate import CONF
    from hydra import compose, initialize_config_dir
    with initialize_config_dir(config_dir=CONF, version_base=None):
        cfg = compose("generate", overrides=[f"out_dir={tmp_path}"])
    generate.generate(cfg)
    frame = loaders.load(tmp_path / "mars" / "data_all.csv")
    pred = proficiency.label(proficiency.person_features(frame, rate_hz=50.0))
    truth = loaders.load_proficiency(tmp_path / "mars" / "overall_proficiency.csv")
    assert proficiency.agreement(pred, truth) >= 0.5
