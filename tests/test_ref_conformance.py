"""REF's trial logs, converted to the engine's log, give REF's printed metrics with `definitions="ref"`.

The four logs and the metrics REF's script printed for them live outside the repository
(../shared/reference/refvip-trials next to the checkout, or $VIP_REF_DIR); the test skips
without them.

Tolerances come from the row conventions (`vip.data.ref_trials`): a log of F frames and C
crashes has N = F + C + 1 REF rows and F rows here, REF's means include k = C + 1 rows ours
lack, and nothing else differs. So each printed value must lie in the range our value can reach
by adding k rows whose values are bounded by M:

* d-entries (pct_destab, mean |d|): the k rows are REF's initial and reset rows, d = 0 and flag 0,
  so M = 0 and the range is the single value ours·F/N;
* states (θ, ω moments): the k rows are the C beyond-boundary crash-frame states and the last
  frame's end state, each one physics step from one of our rows, so M = our largest |x| plus
  what one step can add (drift, kick and gravity over dt under REF's physics);

plus half a unit in the last printed digit (REF printed 2 decimals, 4 for mean |d|). The range
of a mean of |x| is [ours·F/N, (ours·F + k·M)/N]; for RMS and SD the same holds for the squares,
with (M + mean |x|)² for the SD's added squared deviations (|mean x| ≤ mean |x|).
"""
from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

from vip.data.ref_trials import REF_PHYSICS, read_ref_trial
from vip.metrics import destabilizing, per_trial


def ref_dir() -> Path:
    env = os.environ.get("VIP_REF_DIR")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2] / "shared" / "reference" / "refvip-trials"


# What REF's metric script printed (refvip-trials/README.md): %destab, crashes, mean |θ|, SD θ,
# mean |ω|, SD ω, RMS ω (degrees, deg/s), mean |d|.
PRINTED = {
    "coperf_lstm_good_sac_airl_300k_crashpred_trial1.csv": (13.55, 0, 11.58, 10.84, 28.88, 31.86, 39.62, 0.2521),
    "pilot_alone_lstm_good_trial1.csv": (23.85, 0, 6.21, 6.63, 37.50, 19.44, 42.10, 0.1206),
    "pilot_alone_gru_med_trial1.csv": (1.00, 0, 5.92, 2.77, 17.27, 7.10, 18.66, 0.1622),
    "pilot_alone_mlp_bad_trial1.csv": (47.77, 2, 19.28, 20.95, 132.41, 76.66, 152.97, 0.4531),
}
ORDER = ("pct_destab", "crashes", "mean_abs_theta_deg", "sd_theta_deg", "mean_abs_omega_deg_s",
         "sd_omega_deg_s", "rms_omega_deg_s", "mean_abs_d")
HALF_DIGIT = {m: 0.005 for m in ORDER} | {"crashes": 0.0, "mean_abs_d": 0.00005}


@pytest.fixture(scope="module", params=sorted(PRINTED))
def case(request):
    path = ref_dir() / request.param
    if not path.is_file():
        pytest.skip(f"REF's trial logs are not available ({path} missing; set VIP_REF_DIR)")
    frame = read_ref_trial(path)
    return request.param, frame, per_trial(frame, "ref", REF_PHYSICS).iloc[0]


def one_step_bounds(frame) -> tuple[float, float]:
    """Largest |θ| (deg) and |ω| (deg/s) a state one physics step after one of `frame`'s rows
    can have under REF's physics: ω gains at most the kick and gravity's k_g·dt, θ at most the
    drift plus dt times that ω."""
    p = REF_PHYSICS
    omega = (frame["omega_deg_s"].abs().max()
             + math.degrees((p.joystick_gain_rad_s2 + p.k_gravity_rad_s2) * p.dt_s))
    theta = frame["theta_deg"].abs().max() + math.degrees(p.zero_input_drift_rad) + p.dt_s * omega
    return theta, omega


def reachable(metric: str, row, frame) -> tuple[float, float]:
    """Range of REF's value of `metric`: ours over F rows plus k = C + 1 rows bounded by M."""
    F = len(frame)
    k = int(frame["crash"].sum()) + 1
    N = F + k
    theta_max, omega_max = one_step_bounds(frame)
    ours = row[metric]
    if metric in ("pct_destab", "mean_abs_d"):
        return ours * F / N, ours * F / N
    M = theta_max if "theta" in metric else omega_max
    if metric.startswith("mean_abs"):
        return ours * F / N, (ours * F + k * M) / N
    if metric == "rms_omega_deg_s":
        return math.sqrt(ours**2 * F / N), math.sqrt((ours**2 * F + k * M**2) / N)
    mean_abs = row["mean_abs_theta_deg" if "theta" in metric else "mean_abs_omega_deg_s"]
    return math.sqrt(ours**2 * F / N), math.sqrt((ours**2 * F + k * (M + mean_abs) ** 2) / N)


@pytest.mark.parametrize("metric", ORDER)
def test_printed_metric_within_the_row_convention_range(case, metric):
    name, frame, row = case
    printed = PRINTED[name][ORDER.index(metric)]
    if metric == "crashes":
        assert row[metric] == printed
        return
    lo, hi = reachable(metric, row, frame)
    tol = HALF_DIGIT[metric]
    assert lo - tol <= printed <= hi + tol, (
        f"{name} {metric}: ours {row[metric]:.4f}, REF {printed}, range [{lo:.4f}, {hi:.4f}]")


def test_ref_destabilizing_reproduces_every_logged_flag(case):
    _, frame, _ = case
    ours = destabilizing(frame["theta_deg"], frame["omega_deg_s"], frame["d"], "ref", REF_PHYSICS)
    np.testing.assert_array_equal(ours.to_numpy(), frame["destabilizing"].to_numpy())


def test_the_paper_evaluation_point_misses_refs_printed_value(case):
    # The range check can fail: before the kick (the paper's point) the co-performance log
    # gives 12.68 % against REF's 13.55 %, the Medium pilot's 0 % against 1.00 %.
    name, frame, ref_row = case
    paper = per_trial(frame, "paper", REF_PHYSICS).iloc[0]
    if paper["pct_destab"] == ref_row["pct_destab"]:
        pytest.skip("the paper's and REF's evaluation points give the same flags on this log")
    lo, hi = reachable("pct_destab", paper, frame)
    assert not lo - HALF_DIGIT["pct_destab"] <= PRINTED[name][0] <= hi + HALF_DIGIT["pct_destab"]
