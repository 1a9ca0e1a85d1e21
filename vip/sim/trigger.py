"""Assistance gating and the pilot's acceptance / reaction-delay / execution-noise model.

The exact rule (paper §4.3 / DESIGN §4), per trial and per 5-ms step n:

    triggered_n = (alarm_n ∧ |θ_n| > safe_deg) ∨ |θ_n| > danger_deg
        alarm_n = the crash predictor's last evaluated probability > threshold (held between its
        updates; never set where it was not evaluated). Without a predictor alarm is False, so
        triggered_n = |θ_n| > safe_deg (the angle-only gate).

A *suggestion episode* is a maximal run of triggered steps; it starts at step s. At s a reaction
delay τ = reaction_delay_s + U(−jitter, +jitter) is drawn (once per episode) and rounded to whole
steps, δ = round(τ / dt). The assistant issues a suggestion a_n every triggered step. Then

    n − s < δ            : d_n = pilot_n                      (still reacting; actor = pilot)
    n − s ≥ δ, u_n < p   : d_n = a_{n−δ} + U(−noise, +noise)   (suggestion issued δ steps ago;
                                                               actor = assistant)
    n − s ≥ δ, u_n ≥ p   : d_n = pilot_n                      (pilot ignores it this step)
    not triggered        : d_n = pilot_n

with p = acceptance_prob, u_n ~ U(0, 1) drawn per step. d_n is then clipped to [−1, 1].
That is `follow: lagged` (the default, DESIGN §4): a constant lag δ for the whole episode. With
`follow: onset` the delay applies only at the episode's start: from n − s ≥ δ on, an accepted
step executes the current suggestion a_n + U(−noise, +noise) (a pilot who reacts to the cue
appearing, then tracks it). The choice matters: a 0.4-s constant lag around a pendulum whose time
constant is ~0.37 s turns a high-gain RL assistant's suggestions into destabilizing ones.
All draws come from the trial's own engine generator, so trial i of every cell of a pilot sees the
same initial state, reset states, u_n, noise and τ draws (common random numbers).

REF's quirks (queue popped twice per accepted frame, noise on the pilot's own actions, delay
redrawn each frame) are not reproduced.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

ACTOR_PILOT = 1
ACTOR_ASSISTANT = 3


@dataclass(frozen=True)
class GateParams:
    """Angle gates (degrees) and the crash-probability threshold (strict >)."""

    safe_deg: float = 12.0
    danger_deg: float = 15.0
    threshold: float = 0.8


def triggered(theta_rad: np.ndarray, alarm: np.ndarray | None, gate: GateParams) -> np.ndarray:
    a = np.abs(theta_rad)
    beyond_safe = a > math.radians(gate.safe_deg)
    if alarm is None:
        return beyond_safe
    return (alarm & beyond_safe) | (a > math.radians(gate.danger_deg))


class SuggestionFollower:
    """Per-trial episode state for the acceptance / delay / noise rule above.

    `assistant_history[b, n]` must hold the assistant's raw output at step n (the engine writes it
    before calling `execute`)."""

    FOLLOW = ("lagged", "onset")

    def __init__(self, n_trials: int, acceptance_prob: float, dt_s: float, follow: str = "lagged"):
        if follow not in self.FOLLOW:
            raise ValueError(f"follow={follow!r}: expected one of {', '.join(self.FOLLOW)}")
        self.lagged = follow == "lagged"
        self.p = acceptance_prob
        self.dt_s = dt_s
        self.prev_triggered = np.zeros(n_trials, dtype=bool)
        self.start = np.zeros(n_trials, dtype=np.int64)
        self.delay = np.zeros(n_trials, dtype=np.int64)
        self.rows = np.arange(n_trials)
        self.pilot_only = np.full(n_trials, ACTOR_PILOT, dtype=np.int8)

    def end_episode(self, rows: np.ndarray) -> None:
        """After a crash/reset the running episode ends (a new one starts when triggered again)."""
        self.prev_triggered[rows] = False

    def execute(
        self,
        n: int,
        trig: np.ndarray,
        pilot: np.ndarray,
        assistant_history: np.ndarray,
        accept_u: np.ndarray,
        noise: np.ndarray,
        tau_s: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Executed deflection (before clipping) and actor code for step n of every trial."""
        if not trig.any():  # the common case: nobody needs help
            self.prev_triggered = trig
            return pilot, self.pilot_only
        new = trig & ~self.prev_triggered
        if new.any():
            self.start[new] = n
            self.delay[new] = np.rint(tau_s[new] / self.dt_s).astype(np.int64)
        self.prev_triggered = trig
        follow = trig & (n - self.start >= self.delay) & (accept_u < self.p)
        if not follow.any():
            return pilot, self.pilot_only
        issued = np.clip(n - self.delay, 0, None) if self.lagged else n
        suggestion = assistant_history[self.rows, issued] + noise
        d = np.where(follow, suggestion, pilot)
        actor = np.where(follow, ACTOR_ASSISTANT, ACTOR_PILOT).astype(np.int8)
        return d, actor
