"""Hand-computed checks of every per-trial metric, the score and the paired statistics."""
from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from vip import metrics
from vip.metrics import aggregate, holm, paired_differences, per_trial, score
from vip.policies.analytic import PDAssistant, PDPilot
from vip.sim.engine import TrialParams, simulate
from vip.sim.physics import PhysicsParams


def make_frame(theta, omega=None, d=None, *, trial=0, crash=(), reset=(0,), triggered=None, actor=None):
    """A per-step log of one trial in the engine's column layout (degrees, deg/s)."""
    n = len(theta)
    omega = np.zeros(n) if omega is None else np.asarray(omega, float)
    d = np.zeros(n) if d is None else np.asarray(d, float)
    flag = lambda idx: np.isin(np.arange(n), list(idx))  # noqa: E731
    return pd.DataFrame({
        "trial": trial, "step": np.arange(n), "t_s": np.arange(n) * 0.005,
        "theta_deg": np.asarray(theta, float), "omega_deg_s": omega, "d": d,
        "actor": np.ones(n, np.int8) if actor is None else np.asarray(actor, np.int8),
        "pilot_action": d, "assistant_action": np.nan,
        "destabilizing": metrics.destabilizing(theta, omega, d),
        "crash_prob": np.nan,
        "triggered": np.zeros(n, bool) if triggered is None else np.asarray(triggered, bool),
        "reset": flag(reset), "crash": flag(crash),
    })


def one(frame, definitions="paper") -> pd.Series:
    out = per_trial(frame, definitions)
    assert len(out) == 1
    return out.iloc[0]


# --- deflection classes ----------------------------------------------------------------------

# (θ, ω, d, destabilizing, anticipatory paper, anticipatory REF)
SIGN_CASES = [
    (+10, +5, +0.5, True, False, False),   # all the same sign: destabilizing
    (-10, -5, -0.5, True, False, False),
    (+10, -5, +0.5, False, True, True),    # θ, d agree, ω opposite: anticipatory (braking)
    (-10, +5, -0.5, False, True, True),
    (+10, +5, -0.5, False, False, True),   # ordinary correction: REF calls it anticipatory
    (-10, -5, +0.5, False, False, True),
    (+10, -5, -0.5, False, False, False),  # d with ω, against θ
    (-10, +5, +0.5, False, False, False),
    (+10, +5, 0.0, False, False, True),    # d = 0: never destab/anticip in the paper
    (+10, 0.0, +0.5, False, False, True),  # ω = 0
    (0.0, +5, +0.5, False, False, False),  # θ = 0
    (0.0, 0.0, 0.0, False, False, False),  # REF's sign test alone gives 1 here (see below)
]


@pytest.mark.parametrize("theta,omega,d,destab,antic_paper,antic_ref", SIGN_CASES)
def test_deflection_classes_every_sign_combination(theta, omega, d, destab, antic_paper, antic_ref):
    assert bool(metrics.destabilizing(theta, omega, d)) is destab
    assert bool(metrics.anticipatory(theta, omega, d, "paper")) is antic_paper
    assert bool(metrics.anticipatory(theta, omega, d, "ref")) is antic_ref


PYVIP = PhysicsParams()
KICK_DEG_S = math.degrees(PYVIP.joystick_gain_rad_s2 * PYVIP.dt_s)  # ≈ 5.73 °/s per unit d


def test_ref_destabilizing_is_evaluated_after_the_joystick_kick():
    # ω = −2 °/s against θ, d = +0.5: the kick (+2.86 °/s) turns ω to +0.86 °/s, so REF flags the
    # push that the paper (sign at the logged state) does not; the mirror image likewise.
    theta, omega, d = np.array([10.0, -10.0, 10.0]), np.array([-2.0, 2.0, 4.0]), np.array([0.5, -0.5, -0.5])
    assert list(metrics.destabilizing(theta, omega, d, "ref")) == [True, True, False]
    assert list(metrics.destabilizing(theta, omega, d, "paper")) == [False, False, False]
    assert 0.5 * KICK_DEG_S > 2.0
    # the kick comes from the physics: half the gain, or half the step, no longer flips ω
    for weak in (PhysicsParams(joystick_gain_rad_s2=10.0), PhysicsParams(dt_s=0.0025)):
        assert list(metrics.destabilizing(theta, omega, d, "ref", weak)) == [False, False, False]


def test_ref_destabilizing_sign_test_and_zero_input_drift():
    # REF's test sign d = sign θ' = sign ω' has no d ≠ 0 clause: d = 0 at θ = ω = 0 counts unless
    # the zero-input drift has moved θ' off 0 (REF's PyVIP: 0.01 rad, so never there).
    zero = np.zeros(1)
    assert metrics.destabilizing(zero, zero, zero, "ref")[0]
    assert not metrics.destabilizing(zero, zero, zero, "ref", PhysicsParams(zero_input_drift_rad=0.01))[0]
    assert not metrics.destabilizing(zero, zero, zero, "paper")[0]


def test_per_trial_ref_pct_destab_uses_the_given_physics():
    f = make_frame([10, -10, 10, 5], omega=[-2, 2, 4, 1], d=[0.5, -0.5, -0.5, 0.2])
    assert one(f, "paper")["pct_destab"] == pytest.approx(25.0)  # only the last step
    assert one(f, "ref")["pct_destab"] == pytest.approx(75.0)
    weak = PhysicsParams(joystick_gain_rad_s2=10.0)
    assert per_trial(f, "ref", weak).iloc[0]["pct_destab"] == pytest.approx(25.0)
    assert per_trial(f, "paper", weak).iloc[0]["pct_destab"] == pytest.approx(25.0)


def test_pct_destab_and_anticip_denominator_is_all_steps():
    th, om, d, *_ = zip(*SIGN_CASES)
    row = one(make_frame(th, om, d))
    n = len(SIGN_CASES)  # 12 steps, 2 destab, 2 anticip (paper), 6 anticip (REF)
    assert row["pct_destab"] == pytest.approx(100 * 2 / n)
    assert row["pct_anticip"] == pytest.approx(100 * 2 / n)
    assert one(make_frame(th, om, d), "ref")["pct_anticip"] == pytest.approx(100 * 6 / n)


def test_ref_and_paper_definitions_differ_on_built_case():
    # corrective deflections (against θ and ω) and a dip from 15° to 10°
    f = make_frame([15, 14, 10, 9], omega=[5, 5, 5, 5], d=[-0.5, -0.5, -0.5, -0.5])
    paper, ref = one(f, "paper"), one(f, "ref")
    assert paper["pct_anticip"] == 0.0 and ref["pct_anticip"] == 100.0
    assert paper["recoveries"] == 0 and ref["recoveries"] == 1  # 11.46° threshold crossed
    assert paper["pct_destab"] == ref["pct_destab"] == 0.0
    assert metrics.DEFINITIONS["ref"].recovery_threshold_deg == pytest.approx(11.459, abs=1e-3)
    with pytest.raises(ValueError):
        per_trial(f, "nope")


# --- counts -------------------------------------------------------------------------------------

def test_crashes_counted_from_crash_flags():
    f = make_frame([10, 40, 59, 12, 30, 58, 8], crash=(2, 5), reset=(0, 3, 6))
    assert one(f)["crashes"] == 2


def test_recovery_sequence():
    # out at 25, back at 15 (1); out at 22, back at 19 (2); exactly 20 counts as within
    assert one(make_frame([10, 25, 30, 15, 5, 22, 19]))["recoveries"] == 2
    assert one(make_frame([25, 20]))["recoveries"] == 1
    assert one(make_frame([20, 25, 21]))["recoveries"] == 0  # still beyond at the end


def test_crash_in_the_middle_of_would_be_recovery_is_not_a_recovery():
    # excursion 25→40→59 ends in a crash; the next row is the reset state at 10° (not a
    # recovery); the second excursion 25→15 is a recovery.
    f = make_frame([10, 25, 40, 59, 10, 25, 15], crash=(3,), reset=(0, 4))
    row = one(f)
    assert row["crashes"] == 1 and row["recoveries"] == 1
    # without the crash flag the 59→10 transition would count: the flag is what matters
    assert one(make_frame([10, 25, 40, 59, 10, 25, 15]))["recoveries"] == 2


def test_recoveries_do_not_cross_trial_boundaries():
    f = pd.concat([make_frame([10, 25, 30], trial=0), make_frame([10, 12, 25, 5], trial=1)])
    out = per_trial(f)
    assert list(out.index) == [0, 1]
    assert list(out["recoveries"]) == [0, 1]


# --- moments ------------------------------------------------------------------------------------

def test_moments_on_four_samples():
    f = make_frame([1, -1, 3, 5], omega=[1, 2, 3, 4], d=[0.5, -0.5, 0.0, 1.0])
    row = one(f)
    assert row["mean_abs_theta_deg"] == pytest.approx(2.5)
    assert row["sd_theta_deg"] == pytest.approx(math.sqrt(5.0))  # mean 2, devs −1 −3 1 3, ddof 0
    assert row["mean_abs_omega_deg_s"] == pytest.approx(2.5)
    assert row["sd_omega_deg_s"] == pytest.approx(math.sqrt(1.25))
    assert row["rms_omega_deg_s"] == pytest.approx(math.sqrt(7.5))  # (1+4+9+16)/4
    assert row["mean_abs_d"] == pytest.approx(0.5)


def test_sd_uses_signed_omega_not_abs():
    row = one(make_frame([0, 0, 0, 0], omega=[2, -2, 2, -2]))
    assert row["sd_omega_deg_s"] == pytest.approx(2.0)
    assert row["mean_abs_omega_deg_s"] == pytest.approx(2.0)
    assert row["rms_omega_deg_s"] == pytest.approx(2.0)


def test_pct_triggered_and_pct_assistant():
    f = make_frame([13, 14, 5, 4], triggered=[True, True, True, False], actor=[1, 3, 3, 1])
    row = one(f)
    assert row["pct_triggered"] == pytest.approx(75.0)
    assert row["pct_assistant"] == pytest.approx(50.0)


def test_row_order_does_not_matter():
    f = pd.concat([make_frame([10, 25, 15, 30], omega=[1, -2, 3, 4], d=[0.1, 0.2, -0.3, 0.4], trial=t)
                   for t in (3, 1)])
    shuffled = f.sample(frac=1.0, random_state=1)
    pd.testing.assert_frame_equal(per_trial(f).sort_index(), per_trial(shuffled))


def test_columns_and_units_named():
    out = per_trial(make_frame([1, 2]))
    assert tuple(out.columns) == metrics.METRICS
    assert out.index.name == "trial"


# --- aggregate and score --------------------------------------------------------------------------

def test_aggregate_sums_counts_and_averages_the_rest():
    pt = pd.DataFrame({"crashes": [1, 2, 4], "recoveries": [0, 3, 3], "pct_destab": [10, 20, 60],
                       "mean_abs_theta_deg": [3, 6, 9]}, index=pd.Index([0, 1, 2], name="trial"))
    agg = aggregate(pt)
    assert agg == {"crashes": 7.0, "recoveries": 6.0, "pct_destab": 30.0, "mean_abs_theta_deg": 6.0}


def test_aggregate_with_nan_trials_averages_the_others_and_never_sums_to_a_false_count():
    pt = pd.DataFrame({"crashes": [1, np.nan, 4], "recoveries": [0, 3, 3], "pct_destab": [10, np.nan, 60],
                       "pct_triggered": [np.nan] * 3}, index=pd.Index([0, 1, 2], name="trial"))
    agg = aggregate(pt)
    assert agg["pct_destab"] == 35.0                      # over the two trials that have a value
    assert agg["recoveries"] == 6.0
    assert math.isnan(agg["crashes"])                     # not 5: trial 1's crashes are unknown
    assert math.isnan(agg["pct_triggered"])               # no trial has it
    assert math.isnan(aggregate(pt[["crashes"]].iloc[:0])["crashes"])   # no trials: unknown, not 0


def test_score_equation_2_by_hand():
    task = {"mean_abs_theta_deg": 12.0, "crashes": 3, "pct_destab": 20.0, "pct_anticip": 10.0,
            "recoveries": 4}
    # (60−12)/60 + (1 − 3/90) + (1 − 0.2) + 0.1 + (4/8 − 3/6) = 0.8 + 0.966667 + 0.8 + 0.1 + 0
    assert score(task, max_recoveries=8, max_crashes=6) == pytest.approx(2.6666666667)
    assert score(pd.Series(task), 4, 3) == pytest.approx(0.8 + 87 / 90 + 0.8 + 0.1 + 1 - 1)


def test_score_guards_zero_maxima_and_rejects_inconsistent_ones():
    task = {"mean_abs_theta_deg": 6.0, "crashes": 0, "pct_destab": 0.0, "pct_anticip": 0.0,
            "recoveries": 0}
    assert score(task, 0, 0) == pytest.approx(0.9 + 1 + 1 + 0)
    with pytest.raises(ValueError):
        score({**task, "crashes": 2}, max_recoveries=0, max_crashes=1)


# --- paired statistics ---------------------------------------------------------------------------

def _cells():
    solo = pd.DataFrame({"crashes": [5, 7, 6, 9, 4, 8], "rms_omega_deg_s": [80, 95, 70, 88, 91, 77.0]},
                        index=pd.Index(range(6), name="trial"))
    assisted = pd.DataFrame({"crashes": [3, 6, 6, 5, 5, 4], "rms_omega_deg_s": [70, 90, 72, 80, 85, 70.0]},
                            index=pd.Index(range(6), name="trial"))
    return assisted, solo


def test_paired_tests_match_scipy():
    assisted, solo = _cells()
    out = paired_differences(assisted, solo)
    for m in ("crashes", "rms_omega_deg_s"):
        a, b = assisted[m].to_numpy(float), solo[m].to_numpy(float)
        assert out.loc[m, "t_p"] == pytest.approx(stats.ttest_rel(a, b).pvalue, rel=1e-12)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            assert out.loc[m, "wilcoxon_p"] == pytest.approx(stats.wilcoxon(a - b).pvalue, rel=1e-12)
        assert out.loc[m, "mean_diff"] == pytest.approx((a - b).mean())
        assert out.loc[m, "mean_assisted"] == pytest.approx(a.mean())
        assert out.loc[m, "mean_solo"] == pytest.approx(b.mean())
        assert out.loc[m, "n"] == 6
    # crashes diffs −2 −1 0 −4 1 −4: mean −5/3; p of the t-test by hand: t = mean/(sd/√n), df 5
    diff = np.array([-2, -1, 0, -4, 1, -4.0])
    t = diff.mean() / (diff.std(ddof=1) / math.sqrt(6))
    assert out.loc["crashes", "t_p"] == pytest.approx(2 * stats.t.sf(abs(t), 5))


def test_cohens_dz_by_hand():
    assert metrics.cohens_dz([1, 2, 3, 4]) == pytest.approx(2.5 / math.sqrt(5 / 3))
    assert math.isnan(metrics.cohens_dz([2, 2, 2]))
    assert math.isnan(metrics.cohens_dz([1.0]))


def test_all_zero_differences_give_nan_with_reason_and_no_warnings():
    a = pd.DataFrame({"crashes": [0, 0, 0], "pct_destab": [1.0, 2.0, 3.0]})
    b = pd.DataFrame({"crashes": [0, 0, 0], "pct_destab": [2.0, 3.0, 4.0]})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = paired_differences(a, b)
    assert math.isnan(out.loc["crashes", "t_p"]) and math.isnan(out.loc["crashes", "wilcoxon_p"])
    assert "all differences zero" in out.loc["crashes", "note"]
    assert "constant" in out.loc["pct_destab", "note"]  # diffs all −1: t undefined
    assert out.loc["pct_destab", "wilcoxon_p"] == pytest.approx(0.25)  # exact, n = 3, all one sign
    assert out.loc["pct_destab", "ci_low"] == out.loc["pct_destab", "ci_high"] == -1.0
    one_pair = paired_differences(a.iloc[:1], b.iloc[:1])
    assert "n < 2" in one_pair.loc["pct_destab", "note"]


def test_bootstrap_ci_is_seeded_and_brackets_the_mean():
    assisted, solo = _cells()
    x = paired_differences(assisted, solo, seed=0)
    y = paired_differences(assisted, solo, seed=0)
    z = paired_differences(assisted, solo, seed=1)
    pd.testing.assert_frame_equal(x, y)
    assert not np.allclose(x[["ci_low", "ci_high"]], z[["ci_low", "ci_high"]])
    cont = np.random.default_rng(5).normal(size=20)
    assert metrics.bootstrap_ci(cont, seed=0) != metrics.bootstrap_ci(cont, seed=1)
    assert (x["ci_low"] <= x["mean_diff"]).all() and (x["mean_diff"] <= x["ci_high"]).all()
    # same resamples as a hand-rolled percentile bootstrap
    diff = (assisted["crashes"] - solo["crashes"]).to_numpy(float)
    rng = np.random.default_rng(0)
    means = diff[rng.integers(0, 6, size=(2000, 6))].mean(axis=1)
    assert x.loc["crashes", "ci_low"] == pytest.approx(np.percentile(means, 2.5))
    assert x.loc["crashes", "ci_high"] == pytest.approx(np.percentile(means, 97.5))


def test_pairing_by_index_and_mismatch_rejected():
    assisted, solo = _cells()
    out = paired_differences(assisted.iloc[::-1], solo)  # order must not matter
    pd.testing.assert_series_equal(out["t_p"], paired_differences(assisted, solo)["t_p"])
    with pytest.raises(ValueError):
        paired_differences(assisted.iloc[:5], solo)


def test_a_nan_trial_drops_out_of_that_metrics_pairs_only():
    assisted, solo = _cells()
    assisted.loc[1, "crashes"] = np.nan                   # trial 1 lacks an assisted value
    solo.loc[4, "crashes"] = np.nan                       # trial 4 lacks a solo value
    out = paired_differences(assisted, solo)
    keep = [0, 2, 3, 5]
    a, b = assisted.loc[keep, "crashes"].to_numpy(float), solo.loc[keep, "crashes"].to_numpy(float)
    assert out.loc["crashes", "n"] == 4 and out.loc["rms_omega_deg_s", "n"] == 6
    assert out.loc["crashes", "mean_assisted"] == pytest.approx(a.mean())   # over the same 4 pairs
    assert out.loc["crashes", "mean_solo"] == pytest.approx(b.mean())
    assert out.loc["crashes", "mean_diff"] == pytest.approx((a - b).mean())
    assert out.loc["crashes", "t_p"] == pytest.approx(stats.ttest_rel(a, b).pvalue, rel=1e-12)
    assert out.loc["crashes", "cohens_dz"] == pytest.approx(metrics.cohens_dz(a - b))
    assert np.isfinite(out.loc["crashes", ["ci_low", "ci_high"]].astype(float)).all()
    full = paired_differences(*_cells())
    pd.testing.assert_series_equal(out.loc["rms_omega_deg_s"], full.loc["rms_omega_deg_s"])


def test_a_metric_without_pairs_is_nan_with_its_reason():
    assisted, solo = _cells()
    assisted["crashes"] = np.nan
    solo.loc[[0, 1, 2, 3, 4], "rms_omega_deg_s"] = np.nan
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = paired_differences(assisted, solo)
    none, one = out.loc["crashes"], out.loc["rms_omega_deg_s"]
    assert none["n"] == 0 and one["n"] == 1
    assert all(math.isnan(none[c]) for c in ("mean_assisted", "mean_solo", "mean_diff", "t_p", "wilcoxon_p",
                                             "cohens_dz", "ci_low", "ci_high"))
    assert math.isnan(one["t_p"]) and "n < 2" in one["note"]
    assert one["mean_diff"] == pytest.approx(70.0 - 77.0)


def test_holm_known_example_and_nan():
    # sorted 0.005 0.01 0.03 0.04 → ×4 ×3 ×2 ×1 = 0.02 0.03 0.06 0.04 → monotone 0.02 0.03 0.06 0.06
    np.testing.assert_allclose(holm([0.01, 0.04, 0.03, 0.005]), [0.03, 0.06, 0.06, 0.02])
    out = holm([0.01, np.nan, 0.04])  # m = 2
    np.testing.assert_allclose(out, [0.02, np.nan, 0.04])
    s = holm(pd.Series([0.5, 0.9], index=["crashes", "pct_destab"]))
    assert list(s.index) == ["crashes", "pct_destab"] and list(s) == [1.0, 1.0]


# --- the real engine -----------------------------------------------------------------------------

def test_metrics_on_real_engine_run():
    log = simulate(PhysicsParams(), TrialParams(n_trials=2, duration_s=2.0, seed=3),
                   PDPilot(delay_s=0.45, noise_sd=0.3), PDAssistant())
    frame = log.to_frame()
    recomputed = metrics.destabilizing(frame["theta_deg"], frame["omega_deg_s"], frame["d"])
    np.testing.assert_array_equal(recomputed.to_numpy(), frame["destabilizing"].to_numpy())
    out = per_trial(frame)
    assert list(out.index) == [0, 1]
    assert np.isfinite(out.to_numpy(float)).all()
    assert ((out[["pct_destab", "pct_anticip", "pct_triggered", "pct_assistant"]] >= 0).all().all())
    assert (out["crashes"] == frame.groupby("trial")["crash"].sum()).all()
    assert (out["mean_abs_theta_deg"] - frame.groupby("trial")["theta_deg"].apply(lambda x: x.abs().mean())
            ).abs().max() < 1e-9
    assert (out["sd_omega_deg_s"] - frame.groupby("trial")["omega_deg_s"].std(ddof=0)).abs().max() < 1e-9
    assert np.isfinite(list(aggregate(out).values())).all()


def test_per_trial_on_a_30_by_6000_cell_equals_each_trial_alone():
    """The vectorised group sums never mix trials, also with rows out of order (its speed is a
    figure in benchmarks/analysis.py)."""
    rng = np.random.default_rng(0)
    B, N = 30, 6000
    n = B * N
    frame = pd.DataFrame({
        "trial": np.repeat(np.arange(B), N), "step": np.tile(np.arange(N), B),
        "theta_deg": rng.normal(0, 20, n), "omega_deg_s": rng.normal(0, 60, n),
        "d": rng.uniform(-1, 1, n), "actor": rng.choice(np.array([1, 3], np.int8), n),
        "triggered": rng.uniform(size=n) < 0.3, "reset": np.zeros(n, bool),
        "crash": rng.uniform(size=n) < 0.001,
    })
    together = per_trial(frame.sample(frac=1.0, random_state=1))
    alone = pd.concat([per_trial(g) for _, g in frame.groupby("trial")])
    assert list(together.index) == list(range(B))
    pd.testing.assert_frame_equal(together, alone, check_exact=False, rtol=1e-12, atol=1e-9)
    assert together["crashes"].sum() == frame["crash"].sum()


def test_a_remembered_wilcoxon_p_is_scipys_for_every_vector_of_its_rank_pattern():
    """The report asks scipy once per pattern of signed ranks (and zeros); every other difference
    vector of the pattern — other values, other order — must get scipy's own p."""
    from vip.metrics import _WILCOXON_P, _wilcoxon_p

    rng = np.random.default_rng(3)
    first = np.array([2.0, -1.0, 0.0, 2.0, 5.0, -3.0, 1.0, 0.0, 2.0, -1.0])  # ties and zeros: scipy's permutation branch
    _wilcoxon_p(first)
    for _ in range(20):
        # the same signed ranks from other values: a monotone map of |d| keeps ties and order
        d = rng.permutation(np.sign(first) * (np.abs(first) * rng.uniform(1.5, 3.0) + rng.uniform(0, 1)) * (first != 0))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            want = float(stats.wilcoxon(d).pvalue)
        size = len(_WILCOXON_P)
        assert _wilcoxon_p(d) == (want, "")
        assert len(_WILCOXON_P) == size  # answered from the remembered pattern
    for n in (5, 13, 14, 30):  # every branch: permutation (≤ 13 with ties), normal (> 13 with ties), exact (no ties)
        for d in (rng.integers(-3, 4, size=n).astype(float), rng.normal(size=n)):
            if np.any(d != 0):
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    assert _wilcoxon_p(d)[0] == float(stats.wilcoxon(d).pvalue)


def test_the_counted_sign_flip_p_is_scipys_permutation_p():
    """With ties or zeros at n ≤ 13 the p is counted (`_sign_flip_p`), not asked of scipy's
    permutation test: it must be scipy's p to the last bit, for every pattern tried."""
    from vip.metrics import PERMUTATION_MAX_N, _WILCOXON_P, _wilcoxon_p

    rng = np.random.default_rng(11)
    tried = 0
    for n in range(2, PERMUTATION_MAX_N + 1):
        for _ in range(4):
            d = rng.integers(-4, 5, size=n).astype(float) * rng.choice([1.0, 2.5], size=n)
            if not np.any(d != 0):
                continue
            _WILCOXON_P.clear()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                want = float(stats.wilcoxon(d).pvalue)
            assert _wilcoxon_p(d)[0] == want, d
            tried += 1
    assert tried > 40


def test_paired_t_ps_equals_one_test_per_column_bit_for_bit():
    from vip.metrics import paired_t_p, paired_t_ps

    rng = np.random.default_rng(3)
    for n in (1, 2, 3, 10, 30):
        for case in range(40):
            a = rng.normal(size=(n, 12)) * rng.choice([1.0, 100.0, 1e-3])
            b = a + rng.normal(size=a.shape)
            if case % 2:
                a, b = np.round(a), np.round(b)  # counts, with ties
            b[:, 3] = a[:, 3] + 0.5  # constant differences
            b[:, 4] = a[:, 4]  # none
            if n > 2 and case % 3 == 0:
                a[rng.integers(n), 5] = np.nan  # a trial without a value
                b[:, 6] = np.nan
            got = paired_t_ps(a, b)
            for j in range(12):
                ok = ~(np.isnan(a[:, j]) | np.isnan(b[:, j]))
                want = paired_t_p(a[ok, j], b[ok, j])[0]
                assert (np.isnan(want) and np.isnan(got[j])) or got[j] == want, (n, case, j)
