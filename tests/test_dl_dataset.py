"""Windowed datasets: alignment, segments never crossing a crash or reset, split disjointness."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from vip.training import dl_dataset as dd


def hand_frame(rate_hz: float = 50.0) -> pd.DataFrame:
    """Two people × 3 trials; trial 1 of person A has a crash (phase 4) and a reset (phase 1).

    θ encodes (row index), ω = −θ, d = θ/1000, so every value says where it came from."""
    rows = []
    spec = {("a_P1", "Good"): [12, 12, 12], ("b_P2", "Bad"): [10, 10, 10]}
    k = 0
    for (subject, prof), lengths in spec.items():
        for trial, n in enumerate(lengths, start=1):
            for i in range(n):
                phase = 3
                if subject == "a_P1" and trial == 1:
                    phase = 4 if i == 5 else 1 if i == 6 else 3
                rows.append(dict(subject=subject, day=1, trial=trial, trial_key=f"{subject}/{trial}",
                                 phase=phase, t_s=i / rate_hz, theta_rad=float(k), omega_rad_s=-float(k),
                                 d=k / 1000.0, proficiency=prof))
                k += 1
    f = pd.DataFrame(rows)
    f["subject"] = f["subject"].astype("category")
    f["proficiency"] = pd.Categorical(f["proficiency"], categories=["Good", "Medium", "Bad"])
    return f


def test_window_columns_and_target_alignment():
    f = hand_frame()
    w, _ = dd.build_windows(f, n_steps=3, n_future=2, pad="none")
    X = w.windows()
    assert X.shape[1:] == (3, 3)
    # columns in order θ, ω, d; oldest → newest consecutive rows; target = d two rows later
    assert np.allclose(X[:, :, 1], -X[:, :, 0])
    assert np.allclose(X[:, :, 2], X[:, :, 0] / 1000.0)
    assert np.allclose(np.diff(X[:, :, 0], axis=1), 1.0)
    assert np.allclose(w.targets, (X[:, -1, 0] + 2) / 1000.0, atol=1e-6)


def test_windows_never_cross_crash_or_reset():
    f = hand_frame()
    phase = f["phase"].to_numpy()
    trial = f.groupby(["subject", "day", "trial"], observed=True).ngroup().to_numpy()
    for pad in ("edge", "none"):
        w, _ = dd.build_windows(f, n_steps=4, n_future=1, pad=pad)
        X = w.windows()
        rows = X[:, :, 0].astype(int)  # θ is the row index
        target_rows = np.rint(w.targets * 1000).astype(int)
        assert (phase[rows] == 3).all() and (phase[target_rows] == 3).all()
        assert (trial[rows] == trial[target_rows][:, None]).all()
        # a window and its target lie in one segment: no phase-1/4 row between them
        for r, t in zip(rows, target_rows):
            assert (phase[r.min(): t + 1] == 3).all()
    # rows 0..4 precede the crash: with edge padding the first window repeats row 0
    w, _ = dd.build_windows(f, n_steps=4, n_future=1, pad="edge")
    assert w.windows([0])[0, :, 0].tolist() == [0, 0, 0, 0]
    # the segment after the reset starts at row 7 and is padded with row 7, never with row ≤ 6
    after = w.windows()[:, :, 0]
    assert not ((after.min(1) < 7) & (after.max(1) >= 7)).any()


def test_edge_padding_counts():
    f = hand_frame()
    w_edge, _ = dd.build_windows(f, n_steps=4, n_future=1, pad="edge")
    w_none, _ = dd.build_windows(f, n_steps=4, n_future=1, pad="none")
    # segments: 5, 5 (after the reset), 12, 12, 10, 10, 10 rows; edge: L−1 each; none: L−4
    lengths = [5, 5, 12, 12, 10, 10, 10]
    assert len(w_edge) == sum(L - 1 for L in lengths)
    assert len(w_none) == sum(max(L - 4, 0) for L in lengths)


def test_window_samples_at_the_data_rate():
    f = hand_frame(rate_hz=50.0)
    assert dd.sample_rate_of(f) == 50.0
    splits, rate = dd.make_splits(f, dd.DatasetSpec(window_s=0.06, future_s=0.04, subset="good_med_bad"))
    assert rate == 50.0
    assert splits["train"].n_steps == 4 and splits["train"].n_future == 2


def test_split_by_trial_is_disjoint_and_covers_every_trial():
    f = hand_frame()
    parts = dd.split_trials(f, 0.34, 0.34, seed=3)
    all_trials = {(s, 1, t) for s in ("a_P1", "b_P2") for t in (1, 2, 3)}
    assert set.union(*parts.values()) == all_trials
    assert not (parts["train"] & parts["validation"]) and not (parts["train"] & parts["test"])
    assert not (parts["validation"] & parts["test"])
    assert parts["validation"] and parts["test"]
    splits, _ = dd.make_splits(f, dd.DatasetSpec(window_s=0.04, subset="good_med_bad",
                                                 validation_fraction=0.34, test_fraction=0.34), seed=3)
    trial_of_row = f[["subject", "day", "trial"]].astype({"subject": str}).itertuples(index=False, name=None)
    trial_of_row = list(trial_of_row)
    seen = {name: {trial_of_row[int(r)] for r in w.windows()[:, -1, 0]} for name, w in splits.items()}
    assert not (seen["train"] & seen["validation"]) and not (seen["validation"] & seen["test"])
    assert not (seen["train"] & seen["test"])


def test_subsets_and_people_per_group():
    f = hand_frame()
    assert set(dd.select_subset(f, "good")["subject"].astype(str)) == {"a_P1"}
    assert set(dd.select_subset(f, "good_med_bad")["subject"].astype(str)) == {"a_P1", "b_P2"}
    with pytest.raises(ValueError, match="no rows"):
        dd.select_subset(f, "med")
    with pytest.raises(ValueError, match="subset="):
        dd.select_subset(f, "excellent")
    g = pd.concat([f, f.assign(subject=f["subject"].astype(str) + "x")])
    g["subject"] = g["subject"].astype("category")
    assert dd.select_subset(g, "good_med_bad", people_per_group=1)["subject"].nunique() == 2


def test_windows_are_views_not_copies():
    f = hand_frame()
    w, _ = dd.build_windows(f, n_steps=5, n_future=1)
    assert w.view.base is not None and not w.view.flags.owndata


def test_decimation_keeps_segment_boundaries_and_takes_every_kth_row_of_each_segment():
    f = hand_frame(rate_hz=200.0)
    d = dd.decimate(f, 2)
    a1 = d[(d["subject"] == "a_P1") & (d["trial"] == 1)]
    # trial a/1: balancing rows 0-4 | crash row 5 | reset row 6 | balancing rows 7-11 (θ = row index)
    assert a1["theta_rad"].tolist() == [0, 2, 4, 5, 6, 7, 9, 11]
    w, _ = dd.build_windows(d, n_steps=2, n_future=1, pad="none")
    x = w.windows()
    pairs = {(int(a), int(b)) for a, b in x[:, :, 0]}
    assert (4, 7) not in pairs and (0, 2) in pairs and (7, 9) in pairs   # never across the crash
    spec = dd.DatasetSpec(window_s=0.02, subset="good_med_bad", sample_rate_hz=100.0,
                          validation_fraction=0.34, test_fraction=0.34)
    splits, rate = dd.make_splits(f, spec, sample_rate_hz=200.0)
    assert rate == 100.0 and splits["train"].n_steps == 3
    with pytest.raises(ValueError, match=r"sample_rate_hz=30: expected the data's rate \(200 Hz\) divided by a whole"):
        dd.make_splits(f, dd.DatasetSpec(subset="good", sample_rate_hz=30.0), sample_rate_hz=200.0)
    assert dd.decimate(f, 1) is f
