"""Assistance gating and the pilot's response to suggestions: acceptance, reaction delay, noise.

The exact rule (paper §4.3), per trial and per 5-ms step n:

    triggered_n = (alarm_n ∧ |θ_n| > safe_deg) ∨ |θ_n| > danger_deg
        alarm_n = the crash predictor's last evaluated probability > threshold (held between its
        updates; never set where it was not evaluated). Without a predictor alarm is False, so
        triggered_n = |θ_n| > safe_deg (the angle-only gate).

The assistant issues a suggestion a_n every triggered step; u_n ~ U(0, 1), ε_n ~ U(−noise, +noise)
and τ_n = reaction_delay_s + U(−jitter, +jitter) are drawn for every step from the trial's own
engine generator, so trial i of every cell of a pilot sees the same draws (common random numbers).
p = acceptance_prob. What the pilot executes is one of three rules (`trial.follow`); d_n is then
clipped to [−1, 1].

**lagged** (physics time). A *suggestion episode* is a maximal run of triggered steps starting
at step s; its delay is δ = round(τ_s / dt), drawn once per episode.

    n − s < δ            : d_n = pilot_n                      (still reacting; actor = pilot)
    n − s ≥ δ, u_n < p   : d_n = a_{n−δ} + ε_n                (suggestion issued δ steps ago;
                                                               actor = assistant)
    n − s ≥ δ, u_n ≥ p   : d_n = pilot_n                      (pilot ignores it this step)
    not triggered        : d_n = pilot_n

**onset** (physics time): as lagged, but an accepted step executes the current suggestion
a_n + ε_n (the delay applies only at the episode's start: a pilot who reacts to the cue appearing,
then tracks it). A crash ends the running episode under both rules. Which suggestions can be
executed (`usable`): under onset a_n exactly at the steps that follow it (triggered, n − s ≥ δ,
u_n < p: all known before a_n is computed); under lagged a_n at every triggered step n, because
whether n + δ still belongs to the episode is not yet known.

**ref**: the reference implementation's state machine, in simulated time. REF measured its
0.4-s delay on the wall clock of a loop paced at ≤ `ref_frame_rate_hz` frames per second with one
5-ms physics step per frame, so its τ is τ·rate frames (0.12 s of pendulum time at 60 frames/s).
A virtual frame clock gives step n the time t_n = (steps before n that did not end in a crash) /
rate — REF discards the clock tick of a crash frame. Per trial there is a FIFO queue Q of
suggestions and a reference time t_ref (both start empty / 0 and are kept across episodes and
crashes, as REF keeps them). On a triggered step:

    t_n − t_ref < τ_n           : append a_n to Q; d_n = pilot_n + ε_n     (still reacting; pilot)
    else, u_n ≥ p               : d_n = pilot_n + ε_n                      (ignored; pilot)
    else, |Q| ≥ 2               : drop Q's head, pop the next q; d_n = q + ε_n        (assistant)
    else, |Q| = 1               : drop Q's head; d_n = a_n + ε_n                      (assistant)
    else (Q empty)              : t_ref = t_n; d_n = a_n + ε_n                        (assistant)
    not triggered               : d_n = pilot_n (+ ε_n with `pilot_noise`)

(τ_n is redrawn every step; the queue drains two entries per accepted step.) Which suggestions
can be executed (`usable`): pushes and pops may interleave (τ_n is redrawn every step), but a pop
removes two entries unless only one is left, after which Q is empty. So counted from the moment
Q was last empty (head = b), every pop removes the entries at offsets 2j and 2j + 1 and executes
the odd one, and an entry alone at the head (an even offset) is dropped: the executed entries are
exactly those pushed at odd offsets k − b. So a_n can be executed iff it is pushed at an odd
offset, or accepted with |Q| ≤ 1 — both known before a_n is computed; an accepted step with
|Q| ≥ 2 and an ignored one never execute a_n. `pilot_noise` —
ε_n also on the pilot's own executed actions, triggered or not, as REF does in assisted cells —
is on under ref and off under lagged and onset unless `trial.pilot_noise` says otherwise. Solo
cells never get it (REF flew solo pilots without noise).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

ACTOR_PILOT = 1
ACTOR_ASSISTANT = 3
FOLLOW = ("lagged", "onset", "ref")  # the allowed values of trial.follow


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


def make_follower(follow: str, n_trials: int, acceptance_prob: float, dt_s: float, n_steps: int,
                  ref_frame_rate_hz: float, pilot_noise: bool | None, history_rows: np.ndarray | None = None):
    """The follower of rule `follow` (see the module docstring); pilot_noise None = the rule's own.
    `history_rows`: the rows of the assistant history its trials are (None: 0 … n_trials−1)."""
    if follow not in FOLLOW:
        raise ValueError(f"follow={follow!r}: expected one of {', '.join(FOLLOW)}")
    noisy = (follow == "ref") if pilot_noise is None else bool(pilot_noise)
    if follow == "ref":
        return RefFollower(n_trials, acceptance_prob, ref_frame_rate_hz, n_steps, noisy, history_rows)
    return SuggestionFollower(n_trials, acceptance_prob, dt_s, follow, noisy, history_rows)


class SuggestionFollower:
    """Per-trial episode state of the lagged and onset rules.

    `assistant_history[h, n]` must hold the assistant's raw output at step n for the trial whose
    history row is h (`history_rows`; the kernel, `vip.sim.coperf`, writes it before calling
    `execute`)."""

    FOLLOW = ("lagged", "onset")

    def __init__(self, n_trials: int, acceptance_prob: float, dt_s: float, follow: str = "lagged",
                 pilot_noise: bool = False, history_rows: np.ndarray | None = None):
        if follow not in self.FOLLOW:
            raise ValueError(f"follow={follow!r}: expected one of {', '.join(FOLLOW)}")
        self.lagged = follow == "lagged"
        self.p = acceptance_prob
        self.dt_s = dt_s
        self.pilot_noise = pilot_noise
        self.prev_triggered = np.zeros(n_trials, dtype=bool)
        self.start = np.zeros(n_trials, dtype=np.int64)
        self.delay = np.zeros(n_trials, dtype=np.int64)
        self.rows = np.arange(n_trials) if history_rows is None else np.asarray(history_rows)
        self.pilot_only = np.full(n_trials, ACTOR_PILOT, dtype=np.int8)

    def end_episode(self, rows: np.ndarray) -> None:
        """After a crash/reset the running episode ends (a new one starts when triggered again)."""
        self.prev_triggered[rows] = False

    def _episode(self, n: int, trig: np.ndarray, tau_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Start step and delay (steps) of every trial's episode at step n, a new one where it starts."""
        new = trig & ~self.prev_triggered
        if not new.any():
            return self.start, self.delay
        return (np.where(new, n, self.start),
                np.where(new, np.rint(tau_s / self.dt_s).astype(np.int64), self.delay))

    def usable(self, n: int, trig: np.ndarray, accept_u: np.ndarray, tau_s: np.ndarray) -> np.ndarray:
        """The trials whose suggestion a_n `execute` can use, at n or later (module docstring);
        called before `execute(n, …)`, which it does not change."""
        if self.lagged or not trig.any():
            return trig
        start, delay = self._episode(n, trig, tau_s)
        return trig & (n - start >= delay) & (accept_u < self.p)

    def soon(self, n: int, trig: np.ndarray, tau_s: np.ndarray, steps: int) -> np.ndarray:
        """Triggered trials whose suggestion may become usable within `steps` steps from n if they
        stay triggered (a batching hint: evaluating them with the usable ones saves calls)."""
        if self.lagged:
            return trig
        start, delay = self._episode(n, trig, tau_s)
        return trig & (n + steps - 1 - start >= delay)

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
        own = pilot + noise if self.pilot_noise else pilot
        if not trig.any():  # the common case: nobody needs help
            self.prev_triggered = trig
            return own, self.pilot_only
        self.start, self.delay = self._episode(n, trig, tau_s)
        self.prev_triggered = trig
        follow = trig & (n - self.start >= self.delay) & (accept_u < self.p)
        if not follow.any():
            return own, self.pilot_only
        issued = np.clip(n - self.delay, 0, None) if self.lagged else n
        suggestion = assistant_history[self.rows, issued] + noise
        d = np.where(follow, suggestion, own)
        actor = np.where(follow, ACTOR_ASSISTANT, ACTOR_PILOT).astype(np.int8)
        return d, actor


class RefFollower:
    """Per-trial state of the ref rule: the suggestion queue, t_ref and the virtual frame clock.

    The queue of trial b is `queue[b, head[b]:tail[b]]` (at most one entry per step is appended,
    so n_steps columns always suffice). `history_rows`: as in SuggestionFollower."""

    def __init__(self, n_trials: int, acceptance_prob: float, frame_rate_hz: float, n_steps: int,
                 pilot_noise: bool = True, history_rows: np.ndarray | None = None):
        if not frame_rate_hz > 0:
            raise ValueError(f"ref_frame_rate_hz={frame_rate_hz!r}: expected a rate > 0 frames/s")
        self.p = acceptance_prob
        self.frame_s = 1.0 / frame_rate_hz
        self.pilot_noise = pilot_noise
        self.queue = np.zeros((n_trials, max(1, n_steps)))
        self.head = np.zeros(n_trials, dtype=np.int64)
        self.tail = np.zeros(n_trials, dtype=np.int64)
        self.base = np.zeros(n_trials, dtype=np.int64)  # head when Q was last empty (for `usable`)
        self.t_ref_s = np.zeros(n_trials)
        self.frames = np.zeros(n_trials, dtype=np.int64)  # clock ticks counted so far
        self.history_rows = slice(None) if history_rows is None else np.asarray(history_rows)
        self.pilot_only = np.full(n_trials, ACTOR_PILOT, dtype=np.int8)

    def end_episode(self, rows: np.ndarray) -> None:
        """A crash frame's clock tick is discarded (REF); the queue and t_ref are kept."""
        self.frames[rows] -= 1

    def clock_s(self) -> np.ndarray:
        """Virtual wall time of the current step (s), per trial."""
        return self.frames * self.frame_s

    def usable(self, n: int, trig: np.ndarray, accept_u: np.ndarray, tau_s: np.ndarray) -> np.ndarray:
        """The trials whose suggestion a_n `execute` can use, at n or later (module docstring: pushed
        at an odd offset from where Q was last empty, or accepted with |Q| ≤ 1); called before
        `execute(n, …)` on the virtual clock, which it does not change."""
        if not trig.any():
            return trig
        reacting = trig & (self.clock_s() - self.t_ref_s < tau_s)
        length = self.tail - self.head
        offset = np.where(length == 0, 0, self.tail - self.base)
        return (reacting & (offset % 2 == 1)) | (trig & ~reacting & (accept_u < self.p) & (length <= 1))

    def soon(self, n: int, trig: np.ndarray, tau_s: np.ndarray, steps: int) -> np.ndarray:
        """Triggered trials whose suggestion may become usable within `steps` steps from n if they
        stay triggered (a batching hint, as SuggestionFollower.soon): those still reacting (one of
        two consecutive pushes is at an odd offset) and those whose queue drains to one entry by then."""
        reacting = self.clock_s() - self.t_ref_s < tau_s
        return trig & (reacting | (self.tail - self.head <= 2 * steps - 1))

    def execute(
        self,
        n: int,
        trig: np.ndarray,
        pilot: np.ndarray,
        assistant_history: np.ndarray,
        accept_u: np.ndarray,
        noise: np.ndarray,
        tau_s: np.ndarray,
        t_s: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Executed deflection (before clipping) and actor code for step n of every trial.

        `t_s` overrides the virtual clock (to replay a log written on a real clock)."""
        t = self.clock_s() if t_s is None else t_s
        self.frames += 1
        own = pilot + noise if self.pilot_noise else pilot
        if not trig.any():
            return own, self.pilot_only
        a = assistant_history[self.history_rows, n]
        reacting = trig & (t - self.t_ref_s < tau_s)
        if reacting.any():
            r = np.flatnonzero(reacting)
            emptied = r[self.tail[r] == self.head[r]]
            self.base[emptied] = self.tail[emptied]
            self.queue[r, self.tail[r]] = a[r]
            self.tail[r] += 1
        accept = trig & ~reacting & (accept_u < self.p)
        if not accept.any():
            return own, self.pilot_only
        length = self.tail - self.head
        suggestion = a.copy()
        two = np.flatnonzero(accept & (length >= 2))
        suggestion[two] = self.queue[two, self.head[two] + 1]
        self.head[two] += 2
        one = accept & (length == 1)
        self.head[one] += 1
        empty = accept & (length == 0)
        self.t_ref_s[empty] = t[empty] if np.ndim(t) else t
        d = np.where(accept, suggestion + noise, own)
        actor = np.where(accept, ACTOR_ASSISTANT, ACTOR_PILOT).astype(np.int8)
        return d, actor
