"""Lockstep engine: determinism, common random numbers, windows at each policy's own rate."""
import numpy as np
import pytest

from vip.policies.analytic import PDAssistant, PDPilot
from vip.policies.base import D, OMEGA, THETA, StatelessPolicy, window_samples
from vip.sim.engine import CrashGate, TrialParams, simulate
from vip.sim.physics import PhysicsParams

P = PhysicsParams()


class Recorder(StatelessPolicy):
    """Records every window it is handed; outputs a constant."""

    def __init__(self, rate_hz, window_s, out=0.0, include_current=True):
        self.sample_rate_hz, self.window_s, self.future_s = rate_hz, window_s, 0.0
        self._w = window_samples(window_s, rate_hz, include_current)
        self.out, self.calls, self.name = out, [], "recorder"

    @property
    def window_samples(self):
        return self._w

    def act(self, window, rows):
        self.calls.append((window.copy(), rows.copy()))
        return np.full(len(rows), self.out)


def test_same_seed_same_log_and_different_seed_differs():
    a = simulate(P, TrialParams(n_trials=2, duration_s=3, seed=5), PDPilot(), PDAssistant())
    b = simulate(P, TrialParams(n_trials=2, duration_s=3, seed=5), PDPilot(), PDAssistant())
    c = simulate(P, TrialParams(n_trials=2, duration_s=3, seed=6), PDPilot(), PDAssistant())
    assert a.to_frame().equals(b.to_frame())
    assert not np.allclose(a.theta_rad, c.theta_rad)


def test_trial_i_pairs_across_cells_and_batch_sizes():
    solo = simulate(P, TrialParams(n_trials=3, duration_s=2, seed=1), PDPilot())
    helped = simulate(P, TrialParams(n_trials=3, duration_s=2, seed=1), PDPilot(), PDAssistant())
    assert np.array_equal(solo.theta_rad[:, 0], helped.theta_rad[:, 0])
    # before any trigger the two cells are step-for-step identical (same pilot noise)
    first = np.argmax(helped.triggered[0]) if helped.triggered[0].any() else helped.n_steps
    assert np.array_equal(solo.d[0, :first], helped.d[0, :first])
    # trial 2 of a 3-trial batch == trial 0 of a batch starting at trial 2
    alone = simulate(P, TrialParams(n_trials=1, duration_s=2, seed=1, first_trial=2), PDPilot())
    assert np.array_equal(alone.theta_rad[0], solo.theta_rad[2])


def test_fifty_hz_window_of_eleven_samples_twenty_ms_apart():
    rec = Recorder(50.0, 0.2, out=0.05)
    log = simulate(P, TrialParams(n_trials=2, duration_s=1.0, seed=0), rec)
    assert len(rec.calls) == 50  # every 4th 5-ms step
    w, rows = rec.calls[30]  # update at step 120
    assert w.shape == (2, 11, 4) and rows.tolist() == [0, 1]
    steps = 120 - 4 * np.arange(10, -1, -1)
    assert np.allclose(w[:, :, THETA], log.theta_rad[:, steps])
    assert np.allclose(w[:, :, OMEGA], log.omega_rad_s[:, steps])  # ω in its own column
    assert np.allclose(w[:, :, D], log.d[:, steps - 1])  # deflection executed on the step before
    assert not np.allclose(w[:, :, THETA], w[:, :, OMEGA])


def test_window_after_a_crash_holds_only_the_reset_state():
    pilot = Recorder(200.0, 0.05, out=1.0)  # full deflection: crashes quickly
    log = simulate(P, TrialParams(n_trials=1, duration_s=2.0, seed=0), pilot)
    crash_steps = np.flatnonzero(log.crash[0])
    assert crash_steps.size >= 1
    n = crash_steps[0] + 1  # first step from the reset state
    w, _ = pilot.calls[n]
    assert np.allclose(w[0, :, THETA], log.theta_rad[0, n]) and np.allclose(w[0, :, OMEGA], 0.0)
    assert log.reset[0, n] and log.reset[0, 0]
    assert np.all(np.abs(np.degrees(log.theta_rad[0])) < 60.0)  # beyond-limit states are not rows


def test_gated_crash_predictor_is_evaluated_only_where_it_can_change_the_decision():
    pred = Recorder(50.0, 1.0, out=0.9, include_current=False)
    log = simulate(P, TrialParams(n_trials=3, duration_s=10, seed=0), PDPilot(), PDAssistant(),
                   CrashGate(pred, evaluate="gated"))
    assert all(w.shape[1] == 50 for w, _ in pred.calls)
    deg = np.abs(np.degrees(log.theta_rad))
    evaluated = ~np.isnan(log.crash_prob)
    upd = np.arange(log.n_steps) % 4 == 0
    assert evaluated.any()
    assert np.all((deg[evaluated] > 12) & (deg[evaluated] <= 15) | ~upd[None, :].repeat(3, 0)[evaluated])
    inside = (deg > 12) & (deg <= 15) & upd[None, :]
    assert np.all(evaluated[inside])
    full = Recorder(50.0, 1.0, out=0.9, include_current=False)
    log2 = simulate(P, TrialParams(n_trials=3, duration_s=10, seed=0), PDPilot(), PDAssistant(),
                    CrashGate(full, evaluate="always"))
    assert not np.isnan(log2.crash_prob).any()
    assert len(full.calls) == 10 * 50


def test_no_assistant_means_the_pilot_always_acts():
    log = simulate(P, TrialParams(n_trials=2, duration_s=2, seed=0), PDPilot())
    assert np.all(log.actor == 1)
    assert np.isnan(log.assistant_action).all()


@pytest.mark.parametrize("n", [1, 7])
def test_shapes(n):
    log = simulate(P, TrialParams(n_trials=n, duration_s=0.5), PDPilot())
    assert log.theta_rad.shape == (n, 100)
    assert len(log.to_frame()) == n * 100
