"""Rule labels, paired crash differences per rule and the sensitivity figure (vip.sensitivity)."""
import numpy as np
import pandas as pd
import pytest

from vip import figures, sensitivity


def test_rule_labels_and_pendulum_delay():
    assert sensitivity.rule_label("lagged", 0.0, 60, 0.8) == "immediate (τ=0)"
    assert sensitivity.rule_label("onset", 0.2, 60, 0.8) == "onset τ=0.2 s"
    assert sensitivity.rule_label("ref", 0.4, 20, 0.5) == "ref 20 fps, p=0.5"
    assert sensitivity.pendulum_delay_s("ref", 0.4, 60) == pytest.approx(0.12)
    assert sensitivity.pendulum_delay_s("lagged", 0.4, 60) == 0.4


def trials_frame():
    rows = []
    for follow, tau, rate, p in [("lagged", 0.4, 60.0, 0.8), ("ref", 0.4, 60.0, 0.8), ("ref", 0.4, 60.0, 0.5)]:
        for pilot in ("good_mars", "bad_mars"):
            for trial in range(3):
                for assistant, extra in (("none", 0), ("sac", 1 if follow == "lagged" else -1)):
                    base = {"good_mars": 1, "bad_mars": 5}[pilot] + trial
                    rows.append({"pilot": pilot, "assistant": assistant, "trial": trial, "follow": follow,
                                 "reaction_delay_s": tau, "ref_frame_rate_hz": rate, "acceptance_prob": p,
                                 "crashes": base + extra + (trial == 2 and assistant == "sac")})
    return pd.DataFrame(rows)


def test_crash_differences_pair_by_pilot_and_trial_within_each_rule(tmp_path):
    d = sensitivity.crash_differences(trials_frame())
    assert set(d["rule"]) == {"lagged τ=0.4 s", "ref 60 fps", "ref 60 fps, p=0.5"}
    lag = d[d["rule"] == "lagged τ=0.4 s"].iloc[0]
    diffs = np.array([1, 1, 2, 1, 1, 2])  # per (pilot, trial): +1, and +1 more on trial 2
    assert lag["mean_diff"] == pytest.approx(diffs.mean())
    assert lag["n"] == 6 and lag["n_pilots"] == 2
    assert lag["ci95_low"] < lag["mean_diff"] < lag["ci95_high"]
    ref = d[d["rule"] == "ref 60 fps"].iloc[0]
    assert ref["mean_diff"] == pytest.approx(np.array([-1, -1, 0, -1, -1, 0]).mean())
    assert ref["pendulum_delay_s"] == pytest.approx(0.12)
    panels = sensitivity.panels(d)
    assert set(panels["acceptance (default rule)"]["rule"]) == {"ref 60 fps", "ref 60 fps, p=0.5"}
    png = sensitivity.figure(d, tmp_path / "s.png")
    assert png.exists() and png.stat().st_size > 10_000
    assert figures.problems(png) == []


def test_rules_come_in_the_experiments_order_whatever_order_the_store_gives():
    t = sensitivity.with_rules(trials_frame())
    shuffled = t.sample(frac=1.0, random_state=4)
    ordered = sensitivity.in_rule_order(shuffled)
    assert list(dict.fromkeys(ordered["rule"])) == ["lagged τ=0.4 s", "ref 60 fps", "ref 60 fps, p=0.5"]
    pd.testing.assert_frame_equal(sensitivity.crash_differences(ordered),
                                  sensitivity.crash_differences(sensitivity.in_rule_order(t[::-1])))
    for rule, rows in ordered.groupby("rule", sort=False):  # each rule's rows keep their own order
        assert list(rows.index) == [i for i in shuffled.index if shuffled.loc[i, "rule"] == rule]
