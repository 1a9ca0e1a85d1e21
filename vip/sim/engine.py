"""Lockstep co-performance loop over a batch of B trials of one cell, or of several cells at once.

Simulated time only: one iteration is one physics step of dt_s (5 ms); a 30-s trial is 6000
steps; the loop never reads a clock. Every policy is called once per update for the whole batch,
at its own `sample_rate_hz`, and its output is held in between. See `vip.sim.trigger` for the
suggestion rule and `vip.sim.log.TrialLog` for what is recorded per step.

`simulate` runs one cell; `simulate_cells` runs C cells (a pilot and an assistant or None per
cell) in the same loop, calling each distinct policy object once per update for the rows of all
the cells it appears in, and the crash predictor once for all rows. A call of a small network
costs far more per row on 3 rows than on dozens, so batching the cells of a grid — every cell of
a pilot through one pilot call, every cell of an assistant through one assistant call — is what
makes a grid fast. Each cell's log is the one `simulate` gives for that cell alone: exactly for
numpy policies; a torch network may differ in the last float32 bit between batch sizes (~1e-7),
which the dynamics then carry on.

Work not done: an assistant's suggestion a_m can only be executed if step m is triggered — under
lagged a_{n−δ} is used at n only when n − δ ≥ s, the start of the running episode, so step n − δ
is itself triggered; under onset a_n is used at triggered n; under ref a_n is queued or executed
only at triggered n. A *pure* assistant (`policy.pure`: its output depends on its window only, no
generator, no state) is therefore evaluated, with `trial.assistant_evaluate: gated` (default), only
for the rows triggered at some step of its update interval, on the window of its update step
(which the buffer still holds; a row that crashes before it was needed is evaluated before the
reset overwrites its window). Every executed deflection is the one full evaluation gives; the
log's assistant_action is NaN where the assistant was not evaluated (`always` evaluates all rows).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, fields
from typing import Sequence

import numpy as np

from vip.sim.policy import D, DESTAB, OMEGA, THETA, Policy
from vip.sim import physics
from vip.sim.log import TrialLog
from vip.sim.trigger import ACTOR_PILOT, GateParams, make_follower, triggered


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
    follow: str = "ref"  # how the pilot executes suggestions: see vip.sim.trigger
    ref_frame_rate_hz: float = 60.0  # follow=ref: REF's frame clock (one physics step per frame)
    pilot_noise: bool | None = None  # noise on the pilot's own actions in assisted cells; None: on under ref
    assistant_evaluate: str = "gated"  # "gated": a pure assistant only where its suggestion can be used; "always"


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


def engine_draws(p: physics.PhysicsParams, trial: TrialParams, engines: Sequence[np.random.Generator], n_steps: int):
    """The engine's own draws per trial, in a fixed order (independent of the cell's policies):
    initial θ (rad), a pool of reset θ, and per step u (acceptance), ε (execution noise) and τ (s)."""
    R, N = len(engines), n_steps
    n_pool = N // 10 + 10
    theta0, reset_pool = np.empty(R), np.empty((R, n_pool))
    accept_u, noise, tau = np.empty((R, N)), np.empty((R, N)), np.empty((R, N))
    for i, e in enumerate(engines):
        theta0[i] = physics.draw_reset_theta(p, e)
        reset_pool[i] = physics.draw_reset_theta(p, e, size=n_pool)
        accept_u[i] = e.uniform(size=N)
        noise[i] = e.uniform(-trial.execution_noise, trial.execution_noise, size=N)
        tau[i] = trial.reaction_delay_s + e.uniform(
            -trial.reaction_delay_jitter_s, trial.reaction_delay_jitter_s, size=N
        )
    return theta0, reset_pool, accept_u, noise, tau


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
    return simulate_cells(physics_params, trial, pilot, [assistant], crash_gate)[0]


def simulate_cells(
    physics_params: physics.PhysicsParams,
    trial: TrialParams,
    pilot: Policy | Sequence[Policy],
    assistants: Sequence[Policy | None],
    crash_gate: CrashGate | None = None,
    stats: dict | None = None,
) -> list[TrialLog]:
    """Run C cells together — cell c is pilot (or pilot[c]) × assistants[c] — one TrialLog per cell.

    The C·B rows (B = `trial.n_trials`) are laid out cell-major: cell c owns rows c·B … c·B+B−1,
    and row c·B+i is trial `first_trial`+i with its own fresh generators from `trial_generators`,
    so every cell's numbers are those `simulate` gives for that cell alone. Each distinct policy
    object is reset once with all C·B rows' generators of its role and called once per update
    for the rows of the cells it appears in (`rows` = their global indices, the window = those
    rows), so a stateful policy indexes its state by the global row: one pilot object flying
    every cell is evaluated once per update for all of them, and so is one assistant object
    that appears in several cells (e.g. the same assistant for several pilots). The crash
    predictor gets all rows (gated: those where it can change the decision). A cell whose
    assistant is None never follows suggestions (its assistant output is logged as NaN).

    A pilot that maps rows to people (`vip.data.synthetic.population_pilot`) sees the cell-major
    rows, so it belongs in single-cell calls. `stats`, if given, receives per role the seconds,
    calls and rows of its `act` calls (profiling only: nothing simulated depends on a clock)."""
    assistants = list(assistants)
    C = len(assistants)
    if C == 0:
        raise ValueError("simulate_cells needs at least one cell (assistant or None)")
    pilots = [pilot] * C if hasattr(pilot, "act") else list(pilot)
    if len(pilots) != C:
        raise ValueError(f"{len(pilots)} pilots for {C} cells: give one pilot, or one per cell")
    if {id(a) for a in assistants if a is not None} & {id(q) for q in pilots}:
        raise ValueError("one policy object cannot be both a pilot and an assistant")
    p = physics_params
    B = trial.n_trials
    R = C * B
    N = int(round(trial.duration_s / p.dt_s))
    all_rows = np.arange(R)
    gens = [trial_generators(trial.seed, trial.first_trial + r % B) for r in range(R)]

    theta0, reset_pool, accept_u, noise, tau = engine_draws(p, trial, [g["engine"] for g in gens], N)
    n_pool = reset_pool.shape[1]
    n_resets = np.zeros(R, dtype=np.int64)

    pilot_users = _Served.of("pilot", pilots, B, p.dt_s)
    helpers = _Served.of("assistant", assistants, B, p.dt_s)
    for u in helpers:
        u.lazy = trial.assistant_evaluate == "gated" and bool(getattr(u.policy, "pure", False))
    served = pilot_users + helpers
    if crash_gate is not None:
        gate_user = _Served("crash_predictor", crash_gate.predictor, all_rows, R, p.dt_s)
        served.append(gate_user)
    for u in served:
        u.policy.reset(R, [g[u.role] for g in gens])
    pad = max(u.schedule.span for u in served)

    buf = np.zeros((R, pad + N + 1, 4))
    buf[:, : pad + 1, THETA] = theta0[:, None]
    log = TrialLog.empty(R, N, dt_s=p.dt_s, first_trial=trial.first_trial)
    log.reset[:, 0] = True

    theta = theta0.copy()
    omega = np.zeros(R)
    pilot_out = np.zeros(R)
    solo = np.repeat(np.array([a is None for a in assistants]), B)  # rows that never follow
    assist_out = np.where(solo, np.nan, 0.0)
    prob = np.full(R, np.nan)
    alarm = np.zeros(R, dtype=bool)
    assist_hist = np.zeros((R, N)) if helpers else None
    follower = make_follower(trial.follow, R, trial.acceptance_prob, p.dt_s, N, trial.ref_frame_rate_hz,
                             trial.pilot_noise)
    pilot_only = np.full(R, ACTOR_PILOT, dtype=np.int8)
    mixed = bool(helpers) and bool(solo.any())
    gate = crash_gate.gate if crash_gate is not None else GateParams()
    gated = crash_gate is not None and crash_gate.evaluate == "gated"
    safe_rad, danger_rad = np.radians(gate.safe_deg), np.radians(gate.danger_deg)

    def window(s: _Schedule, n: int, sel) -> np.ndarray:
        idx = pad + n - s.offsets
        if isinstance(sel, slice):
            return buf[sel, idx, :]
        return buf[sel[:, None], idx[None, :], :]

    lazy = [u for u in helpers if u.lazy]

    def evaluate_held(u: _Served, need: np.ndarray) -> None:
        """The output a lazy assistant would have given at its last update, for rows `need` (a mask
        over u.rows): the window as it was at that update step, which the buffer still holds."""
        rows = u.rows[need]
        assist_out[rows] = physics.clip_unit(u.act(window(u.schedule, u.updated_at, rows), rows))
        u.fresh[need] = True

    for n in range(N):
        for u in pilot_users:
            if n % u.schedule.every == 0:
                pilot_out[u.sel] = physics.clip_unit(u.act(window(u.schedule, n, u.sel), u.rows))
        for u in helpers:
            if n % u.schedule.every == 0:
                u.updated_at = n
                if u.lazy:  # evaluated below, on the rows whose suggestion can be used
                    u.fresh[:] = False
                    assist_out[u.sel] = np.nan
                else:
                    assist_out[u.sel] = physics.clip_unit(u.act(window(u.schedule, n, u.sel), u.rows))
        if crash_gate is not None and n % gate_user.schedule.every == 0:
            if gated:
                ab = np.abs(theta)
                sel = np.flatnonzero((ab > safe_rad) & (ab <= danger_rad))
                prob = np.full(R, np.nan)
                if sel.size:
                    prob[sel] = gate_user.act(window(gate_user.schedule, n, sel), sel)
            else:
                everyone = window(gate_user.schedule, n, slice(None))
                prob = np.asarray(gate_user.act(everyone, all_rows), float)
            alarm = prob > gate.threshold  # NaN (not evaluated) compares False
        trig = triggered(theta, alarm if crash_gate is not None else None, gate)

        if helpers:
            for u in lazy:
                need = trig[u.rows] & ~u.fresh
                if need.any():
                    evaluate_held(u, need)
            assist_hist[:, n] = assist_out
            d, actor = follower.execute(n, trig, pilot_out, assist_hist, accept_u[:, n], noise[:, n], tau[:, n])
            d = physics.clip_unit(d)
            if mixed and (actor is not pilot_only or follower.pilot_noise):  # solo cells: the pilot's own action
                d = np.where(solo, pilot_out, d)
                actor = np.where(solo, ACTOR_PILOT, actor).astype(np.int8)
        else:
            d, actor = pilot_out, pilot_only
        destab = physics.is_destabilizing(theta, omega, d)
        log.record(n, theta, omega, d, actor, pilot_out, assist_out, destab, prob, trig)

        theta, omega, crashed = physics.step(p, theta, omega, d)
        buf[:, pad + n + 1, THETA] = theta
        buf[:, pad + n + 1, OMEGA] = omega
        buf[:, pad + n + 1, D] = d
        buf[:, pad + n + 1, DESTAB] = destab
        if crashed.any():
            c = np.flatnonzero(crashed)
            for u in lazy:  # the held output must come from the pre-crash window, as when evaluated eagerly
                need = crashed[u.rows] & ~u.fresh
                if need.any() and n + 1 < N and (n + 1) % u.schedule.every != 0:
                    evaluate_held(u, need)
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
            for u in served:
                mine = c[u.mask[c]]
                if mine.size:
                    u.policy.on_crash(mine)
    if stats is not None:  # where the time went (seconds of `act` calls per role): benchmarks read it
        for role in ("pilot", "assistant", "crash_predictor"):
            mine = [u for u in served if u.role == role]
            stats[f"net_{role}_s"] = sum(u.seconds for u in mine)
            stats[f"net_{role}_calls"] = sum(u.calls for u in mine)
            stats[f"net_{role}_rows"] = sum(u.rows_evaluated for u in mine)
    return [_cell_log(log, slice(c * B, (c + 1) * B)) for c in range(C)]


class _Served:
    """One distinct policy object of a call and the rows it serves (global indices, ascending)."""

    def __init__(self, role: str, policy: Policy, rows: np.ndarray, n_rows: int, dt_s: float):
        self.role, self.policy, self.rows = role, policy, rows
        self.updated_at = 0  # step of the last update
        self.lazy = False  # assistants: evaluated only on the rows that need the output
        self.fresh = np.zeros(rows.size, dtype=bool)  # lazy: rows evaluated since the last update
        self.seconds, self.calls, self.rows_evaluated = 0.0, 0, 0  # profiling, read by `stats`
        self.schedule = _Schedule(policy, dt_s)
        contiguous = rows.size and rows[-1] - rows[0] + 1 == rows.size
        self.sel = slice(int(rows[0]), int(rows[-1]) + 1) if contiguous else rows  # fast path: a slice
        self.mask = np.zeros(n_rows, dtype=bool)
        self.mask[rows] = True

    def act(self, window: np.ndarray, rows: np.ndarray) -> np.ndarray:
        t = time.perf_counter()
        out = self.policy.act(window, rows)
        self.seconds += time.perf_counter() - t
        self.calls += 1
        self.rows_evaluated += len(rows)
        return out

    @classmethod
    def of(cls, role: str, per_cell: list, B: int, dt_s: float) -> list["_Served"]:
        """Group the cells by policy object (None = no policy): one entry per distinct object."""
        cells: dict[int, list[int]] = {}
        for c, pol in enumerate(per_cell):
            if pol is not None:
                cells.setdefault(id(pol), []).append(c)
        n_rows = len(per_cell) * B
        return [cls(role, per_cell[cs[0]], (np.asarray(cs)[:, None] * B + np.arange(B)).ravel(), n_rows, dt_s)
                for cs in cells.values()]


def _cell_log(log: TrialLog, sl: slice) -> TrialLog:
    """The rows `sl` of a multi-cell log as that cell's own TrialLog."""
    arrays = {f.name: getattr(log, f.name)[sl] for f in fields(TrialLog)
              if isinstance(getattr(log, f.name), np.ndarray)}
    return TrialLog(dt_s=log.dt_s, first_trial=log.first_trial, **arrays)
