"""Lockstep co-performance loop over a batch of B trials of one cell.

Simulated time only: one iteration is one physics step of dt_s (5 ms); a 30-s trial is 6000
steps; the loop never reads a clock. Every policy is called once per update for the whole batch,
at its own `sample_rate_hz`, and its output is held in between. See `vip.sim.trigger` for the
suggestion rule and `vip.sim.log.TrialLog` for what is recorded per step.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vip.policies.base import D, DESTAB, OMEGA, THETA, Policy
from vip.sim import physics
from vip.sim.log import TrialLog
from vip.sim.trigger import ACTOR_PILOT, GateParams, SuggestionFollower, triggered


@dataclass(frozen=True)
class TrialParams:
    """Per-trial constants of the co-performance model (see conf/trial/default.yaml)."""

    n_trials: int = 3
    duration_s: float = 30.0
    seed: int = 0
    first_trial: int = 0
    acceptance_prob: float = 0.8
    reaction_delay_s: float = 0.4
    reaction_delay_jitter_s: float = 0.05
    execution_noise: float = 0.05


@dataclass(frozen=True)
class CrashGate:
    """A crash predictor and how the engine evaluates it."""

    predictor: Policy
    gate: GateParams = GateParams()
    evaluate: str = "gated"  # "gated": only where it can change the decision; "always"


def trial_generators(seed: int, trial_index: int) -> dict[str, np.random.Generator]:
    """Independent streams of one trial, derived from (run seed, trial index) only.

    Never from the assistant: trial i of every cell of a pilot shares its initial state, resets,
    acceptance/noise/delay draws and the pilot's own noise, so assisted and solo trials pair."""
    ss = np.random.SeedSequence(entropy=int(seed), spawn_key=(int(trial_index),))
    engine, pilot, assistant, crash = ss.spawn(4)
    return {
        "engine": np.random.default_rng(engine),
        "pilot": np.random.default_rng(pilot),
        "assistant": np.random.default_rng(assistant),
        "crash_predictor": np.random.default_rng(crash),
    }


class _Schedule:
    """When a policy updates (every `every` steps) and which buffer rows make its window."""

    def __init__(self, policy: Policy, dt_s: float):
        self.every = max(1, int(round(1.0 / (policy.sample_rate_hz * dt_s))))
        self.offsets = self.every * np.arange(policy.window_samples - 1, -1, -1)
        self.span = int(self.offsets[0]) + 1


def simulate(
    physics_params: physics.PhysicsParams,
    trial: TrialParams,
    pilot: Policy,
    assistant: Policy | None = None,
    crash_gate: CrashGate | None = None,
) -> TrialLog:
    """Run `trial.n_trials` trials of one cell in lockstep and return their per-step log."""
    p = physics_params
    B = trial.n_trials
    N = int(round(trial.duration_s / p.dt_s))
    rows = np.arange(B)
    gens = [trial_generators(trial.seed, trial.first_trial + i) for i in range(B)]

    # Engine draws, in a fixed order per trial (independent of the cell's policies).
    n_pool = N // 10 + 10
    theta0 = np.empty(B)
    reset_pool = np.empty((B, n_pool))
    accept_u = np.empty((B, N))
    noise = np.empty((B, N))
    tau = np.empty((B, N))
    for i, g in enumerate(gens):
        e = g["engine"]
        theta0[i] = physics.draw_reset_theta(p, e)
        reset_pool[i] = physics.draw_reset_theta(p, e, size=n_pool)
        accept_u[i] = e.uniform(size=N)
        noise[i] = e.uniform(-trial.execution_noise, trial.execution_noise, size=N)
        tau[i] = trial.reaction_delay_s + e.uniform(
            -trial.reaction_delay_jitter_s, trial.reaction_delay_jitter_s, size=N
        )
    n_resets = np.zeros(B, dtype=np.int64)

    policies = {"pilot": pilot}
    if assistant is not None:
        policies["assistant"] = assistant
    if crash_gate is not None:
        policies["crash_predictor"] = crash_gate.predictor
    for role, pol in policies.items():
        pol.reset(B, [g[role] for g in gens])
    sched = {role: _Schedule(pol, p.dt_s) for role, pol in policies.items()}
    pad = max(s.span for s in sched.values())

    buf = np.zeros((B, pad + N + 1, 4))
    buf[:, : pad + 1, THETA] = theta0[:, None]
    log = TrialLog.empty(B, N, dt_s=p.dt_s, first_trial=trial.first_trial)
    log.reset[:, 0] = True

    theta = theta0.copy()
    omega = np.zeros(B)
    pilot_out = np.zeros(B)
    assist_out = np.zeros(B)
    prob = np.full(B, np.nan)
    alarm = np.zeros(B, dtype=bool)
    assist_hist = np.zeros((B, N))
    follower = SuggestionFollower(B, trial.acceptance_prob, p.dt_s)
    pilot_only = np.full(B, ACTOR_PILOT, dtype=np.int8)
    gate = crash_gate.gate if crash_gate is not None else GateParams()
    gated = crash_gate is not None and crash_gate.evaluate == "gated"
    safe_rad, danger_rad = np.radians(gate.safe_deg), np.radians(gate.danger_deg)

    def window(role: str, n: int, sel=None):
        idx = pad + n - sched[role].offsets
        return buf[:, idx, :] if sel is None else buf[sel[:, None], idx[None, :], :]

    for n in range(N):
        if n % sched["pilot"].every == 0:
            pilot_out = physics.clip_unit(pilot.act(window("pilot", n), rows))
        if assistant is not None and n % sched["assistant"].every == 0:
            assist_out = physics.clip_unit(assistant.act(window("assistant", n), rows))
        if crash_gate is not None and n % sched["crash_predictor"].every == 0:
            if gated:
                a = np.abs(theta)
                sel = np.flatnonzero((a > safe_rad) & (a <= danger_rad))
                prob = np.full(B, np.nan)
                if sel.size:
                    prob[sel] = crash_gate.predictor.act(window("crash_predictor", n, sel), sel)
            else:
                prob = np.asarray(crash_gate.predictor.act(window("crash_predictor", n), rows), float)
            alarm = prob > gate.threshold  # NaN (not evaluated) compares False
        trig = triggered(theta, alarm if crash_gate is not None else None, gate)

        if assistant is not None:
            assist_hist[:, n] = assist_out
            d, actor = follower.execute(n, trig, pilot_out, assist_hist, accept_u[:, n], noise[:, n], tau[:, n])
            d = physics.clip_unit(d)
        else:
            d, actor = pilot_out, pilot_only
        destab = physics.is_destabilizing(theta, omega, d)
        log.record(n, theta, omega, d, actor, pilot_out, assist_out if assistant is not None else np.nan,
                   destab, prob, trig)

        theta, omega, crashed = physics.step(p, theta, omega, d)
        buf[:, pad + n + 1, THETA] = theta
        buf[:, pad + n + 1, OMEGA] = omega
        buf[:, pad + n + 1, D] = d
        buf[:, pad + n + 1, DESTAB] = destab
        if crashed.any():
            c = np.flatnonzero(crashed)
            log.crash[c, n] = True
            theta[c] = reset_pool[c, n_resets[c] % n_pool]
            n_resets[c] += 1
            omega[c] = 0.0
            buf[c, pad + n + 2 - pad : pad + n + 2, :] = 0.0
            buf[c, pad + n + 2 - pad : pad + n + 2, THETA] = theta[c, None]
            if n + 1 < N:
                log.reset[c, n + 1] = True
            follower.end_episode(c)
            alarm[c] = False
            for pol in policies.values():
                pol.on_crash(c)
    return log
