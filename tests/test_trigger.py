"""The suggestion rule on hand-made sequences (vip.sim.trigger docstring)."""
import numpy as np
import pytest

from vip.sim.trigger import ACTOR_ASSISTANT, ACTOR_PILOT, GateParams, SuggestionFollower, triggered


def test_gate_with_and_without_predictor():
    th = np.radians([11.0, 13.0, 13.0, 16.0, -16.0])
    alarm = np.array([True, True, False, False, False])
    assert triggered(th, alarm, GateParams()).tolist() == [False, True, False, True, True]
    assert triggered(th, None, GateParams()).tolist() == [False, True, True, True, True]
    assert triggered(np.radians([12.0]), np.array([True]), GateParams()).tolist() == [False]  # strict


def run(trig, accept_u, tau_s=0.02, dt=0.005, noise=0.0, p=0.8, follow="lagged"):
    """One trial: pilot always 0.1, assistant output = step index (so we can see which was used)."""
    n_steps = len(trig)
    f = SuggestionFollower(1, p, dt, follow)
    hist = np.arange(n_steps, dtype=float)[None, :]
    out = []
    for n in range(n_steps):
        d, actor = f.execute(n, np.array([trig[n]]), np.array([0.1]), hist, np.array([accept_u[n]]),
                             np.array([noise]), np.array([tau_s]))
        out.append((float(d[0]), int(actor[0])))
    return out


def test_delay_then_suggestion_issued_delay_steps_earlier():
    trig = [False, True, True, True, True, True, True]
    out = run(trig, accept_u=[0.0] * 7, tau_s=0.02)  # δ = 4 steps; episode starts at step 1
    assert [a for _, a in out] == [ACTOR_PILOT] * 5 + [ACTOR_ASSISTANT] * 2
    assert out[5][0] == 1.0 and out[6][0] == 2.0  # a_{n−4}: issued at steps 1 and 2
    assert all(d == 0.1 for d, _ in out[:5])


def test_rejected_steps_use_the_pilot_and_noise_only_on_suggestions():
    trig = [True] * 6
    out = run(trig, accept_u=[0.0, 0.0, 0.9, 0.5, 0.85, 0.1], tau_s=0.01, noise=0.03)  # δ = 2
    assert out[2] == (0.1, ACTOR_PILOT)  # u ≥ 0.8 → pilot, no noise
    assert out[3] == (1.0 + 0.03, ACTOR_ASSISTANT)
    assert out[4] == (0.1, ACTOR_PILOT)
    assert out[5] == (3.0 + 0.03, ACTOR_ASSISTANT)


def test_new_episode_redraws_delay_and_restarts_the_wait():
    trig = [True, True, True, False, True, True, True]
    out = run(trig, accept_u=[0.0] * 7, tau_s=0.01)  # δ = 2
    assert [a for _, a in out] == [1, 1, 3, 1, 1, 1, 3]
    assert out[6][0] == 4.0  # issued at step 4, the new episode's first step


def test_end_episode_after_crash():
    f = SuggestionFollower(1, 1.0, 0.005)
    hist = np.zeros((1, 10))
    for n in range(3):
        f.execute(n, np.array([True]), np.zeros(1), hist, np.zeros(1), np.zeros(1), np.array([0.005]))
    f.end_episode(np.array([0]))
    _, actor = f.execute(3, np.array([True]), np.zeros(1), hist, np.zeros(1), np.zeros(1), np.array([0.005]))
    assert actor[0] == ACTOR_PILOT  # the reaction delay starts again


def test_onset_follow_waits_the_delay_once_then_executes_the_current_suggestion():
    trig = [False, True, True, True, True, True, True]
    out = run(trig, accept_u=[0.0] * 7, tau_s=0.02, follow="onset")  # δ = 4 steps from step 1
    assert [a for _, a in out] == [ACTOR_PILOT] * 5 + [ACTOR_ASSISTANT] * 2
    assert out[5][0] == 5.0 and out[6][0] == 6.0  # a_n, not a_{n−4}
    assert all(d == 0.1 for d, _ in out[:5])
    with pytest.raises(ValueError, match="follow='late'"):
        SuggestionFollower(1, 0.8, 0.005, "late")
