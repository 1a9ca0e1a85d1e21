"""The co-performance step: one rule, shared by the lockstep engine and the real-time loop.

A `CoPerformance` owns R rows (trials) of one call: their state (θ, ω), the history the policies'
windows are cut from (`vip.sim.policy`), each trial's own draws, the pilot-response rule's state
(`vip.sim.trigger`) and the log (`vip.sim.log.TrialLog`). Why one class: the study with people
and the simulated grid must execute, log and reset by the same rule, not by two copies of it.

Per 5-ms step n, in this order:
1. `sense`: every policy at its own rate (`Schedule`), its output held in between — pilots, then
   assistants (a pure one lazily, below), then the crash predictor: gated (`CrashGate.evaluate`),
   only on rows with safe < |θ| ≤ danger, where it can change the decision; alarm = its
   probability > threshold (NaN, not evaluated, is no alarm); then triggered
   (`vip.sim.trigger.triggered`);
2. `follow`: the executed deflection d and its actor by the follow rule (`trial.follow`) on the
   pilot's action and the assistant's suggestions, clipped to [−1, 1]; a row without an assistant
   executes the pilot's own action; cells of several rules in one call: each `Rule`'s rows by
   their own rule, with their own engine draws;
3. `advance`: the destabilizing flag, `TrialLog.record`, `physics.step`, the new state and d
   appended to the history; on a crash: `log.crash`, the trial's next reset angle from its pool,
   the history's reach refilled with the reset state (d = 0, so no window sees the crash), the
   rule's episode ends (`end_episode`), the alarm clears, and every policy's `on_crash`.
`step` is 1–3. A caller with a person in the loop runs `sense`, decides d itself (or by
`follow`), and ends with `advance`; a pilot given as None is such a caller's: it sets `pilot_out`.

Work not done: an assistant's suggestion a_m can only be executed if step m is triggered — under
lagged a_{n−δ} is used at n only when n − δ ≥ s, the start of the running episode, so step n − δ
is itself triggered; under onset a_n is used only at a triggered n that follows it (n − s ≥ δ,
accepted); under ref only if it is pushed at an odd place of the queue or accepted with at most
one entry queued (proofs: `vip.sim.trigger`, `usable`). A *pure* assistant (`policy.pure`: its
output depends on its window only, no generator, no state) is therefore evaluated, with
`trial.assistant_evaluate: usable` (default), only for the rows whose suggestion is usable at some
step of its update interval, on the window of its update step (which the history still holds; a
row that crashes before it was needed is evaluated before the reset overwrites its window). With
the rows that need the output now it evaluates those likely to need it later in the interval
(the rules' `soon`), so that the calls stay as few as when every triggered row is evaluated
(`gated`, the rule before; identical under lagged). Every executed deflection is the one full
evaluation gives; the log's assistant_action is NaN where the assistant was not evaluated (under
`usable`: where its output was not needed yet, so that a cell's log is the one it gets alone;
`always` evaluates all rows).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, fields
from typing import Sequence

import numpy as np

from vip.sim import physics
from vip.sim.log import TrialLog
from vip.sim.policy import D, DESTAB, OMEGA, THETA, Policy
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
    assistant_evaluate: str = "usable"  # ASSISTANT_EVALUATE: usable, gated (every triggered row), always


@dataclass(frozen=True)
class CrashGate:
    """A crash predictor and how it is evaluated."""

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


ASSISTANT_EVALUATE = ("usable", "gated", "always")  # the allowed values of trial.assistant_evaluate
LAZY = ASSISTANT_EVALUATE[:2]  # the modes that skip a pure assistant where its output cannot be used
SHARED_TRIAL_FIELDS = ("n_trials", "duration_s", "seed", "first_trial", "assistant_evaluate")  # one per call
# The pilot-response rule: the fields in which cells of one call may differ. A solo row reads none
# of them: the engine's draws are made in a fixed order whatever their values (`engine_draws`; a
# solo row uses only θ0 and the reset pool, drawn first), and `CoPerformance.follow` gives a solo
# row the pilot's own action, without noise, under every rule; the trigger and the crash predictor
# see only the pendulum and that action. So a solo cell's numbers are the same under every rule.
RULE_FIELDS = tuple(f.name for f in fields(TrialParams) if f.name not in SHARED_TRIAL_FIELDS)


class Rule:
    """The rows of one pilot-response rule in a call (cells may differ in acceptance, delay, noise
    and `follow`, never in the fields of SHARED_TRIAL_FIELDS) and the follower that serves them."""

    def __init__(self, trial: TrialParams, rows: np.ndarray, n_rows: int, dt_s: float, n_steps: int):
        self.trial, self.rows = trial, rows
        alone = rows.size == n_rows  # the common case: one rule for the whole call
        contiguous = rows.size and rows[-1] - rows[0] + 1 == rows.size
        self.sel = slice(int(rows[0]), int(rows[-1]) + 1) if contiguous else rows
        self.follower = make_follower(trial.follow, rows.size, trial.acceptance_prob, dt_s, n_steps,
                                      trial.ref_frame_rate_hz, trial.pilot_noise, None if alone else rows)


class Schedule:
    """When a policy updates (every `every` steps) and which history rows make its window."""

    def __init__(self, policy: Policy, dt_s: float):
        self.every = max(1, int(round(1.0 / (policy.sample_rate_hz * dt_s))))
        self.offsets = self.every * np.arange(policy.window_samples - 1, -1, -1)
        self.span = int(self.offsets[0]) + 1

    def due(self, n: int) -> bool:
        return n % self.every == 0


class Served:
    """One distinct policy object of a call and the rows it serves (global indices, ascending)."""

    def __init__(self, role: str, policy: Policy, rows: np.ndarray, n_rows: int, dt_s: float):
        self.role, self.policy, self.rows = role, policy, rows
        self.updated_at = 0  # step of the last update
        self.lazy = False  # assistants: evaluated only on the rows that need the output
        self.fresh = np.zeros(rows.size, dtype=bool)  # lazy: rows evaluated since the last update
        self.claimed = np.zeros(rows.size, dtype=bool)  # usable: rows whose output was needed since then
        self.seconds, self.calls, self.rows_evaluated = 0.0, 0, 0  # profiling (the engine's `stats`)
        self.schedule = Schedule(policy, dt_s)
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
    def of(cls, role: str, per_cell: list, B: int, dt_s: float) -> list["Served"]:
        """Group the cells by policy object (None = no policy): one entry per distinct object."""
        cells: dict[int, list[int]] = {}
        for c, pol in enumerate(per_cell):
            if pol is not None:
                cells.setdefault(id(pol), []).append(c)
        n_rows = len(per_cell) * B
        return [cls(role, per_cell[cs[0]], (np.asarray(cs)[:, None] * B + np.arange(B)).ravel(), n_rows, dt_s)
                for cs in cells.values()]


class CoPerformance:
    """C cells × B = `trial.n_trials` rows, cell-major: cell c owns rows c·B … c·B+B−1, and row
    c·B+i is trial `first_trial`+i with its own generators (`trial_generators`). `trial`: one
    TrialParams, or one per cell (cells that differ in the pilot-response rule: `Rule`).

    `pilots[c]`, `assistants[c]`: cell c's policies (an assistant None: a solo cell; a pilot None:
    the caller sets `pilot_out`). Each distinct object is reset once with the generators of all
    rows and called once per update for the rows of its cells (by global index). `reach`: history
    rows that a reader outside the kernel cuts windows from (`window`)."""

    def __init__(self, p: physics.PhysicsParams, trial: TrialParams | Sequence[TrialParams],
                 pilots: Sequence[Policy | None], assistants: Sequence[Policy | None],
                 crash_gate: CrashGate | None = None, reach: int = 1):
        C = len(assistants)
        trials = [trial] * C if isinstance(trial, TrialParams) else list(trial)
        if len(trials) != C:
            raise ValueError(f"{len(trials)} trial parameter sets for {C} cells: give one, or one per cell")
        trial = trials[0]
        shared = {f: getattr(trial, f) for f in SHARED_TRIAL_FIELDS}
        if any({f: getattr(t, f) for f in SHARED_TRIAL_FIELDS} != shared for t in trials):
            raise ValueError(f"cells simulated together must share {', '.join(SHARED_TRIAL_FIELDS)}; "
                             "only the pilot-response rule may differ")
        B = trial.n_trials
        R = C * B
        N = int(round(trial.duration_s / p.dt_s))
        self.p, self.trial, self.n_rows, self.n_steps = p, trial, R, N
        self.all_rows = np.arange(R)
        self.gens = [trial_generators(trial.seed, trial.first_trial + r % B) for r in range(R)]
        by_rule: dict[TrialParams, list[int]] = {}
        for c, t in enumerate(trials):
            by_rule.setdefault(t, []).append(c)
        self.rules = [Rule(t, (np.asarray(cs)[:, None] * B + np.arange(B)).ravel(), R, p.dt_s, N)
                      for t, cs in by_rule.items()]
        theta0, self.reset_pool, self.accept_u, self.noise, self.tau = self._engine_draws()
        self.n_resets = np.zeros(R, dtype=np.int64)

        self.pilots = Served.of("pilot", list(pilots), B, p.dt_s)
        self.helpers = Served.of("assistant", list(assistants), B, p.dt_s)
        for u in self.helpers:
            u.lazy = trial.assistant_evaluate in LAZY and bool(getattr(u.policy, "pure", False))
        self.lazy = [u for u in self.helpers if u.lazy]
        self.strict = trial.assistant_evaluate == "usable"  # the rules' `usable`, not only triggered
        self.served = self.pilots + self.helpers
        self.gate_user = None
        if crash_gate is not None:
            self.gate_user = Served("crash_predictor", crash_gate.predictor, self.all_rows, R, p.dt_s)
            self.served.append(self.gate_user)
        for u in self.served:
            u.policy.reset(R, [g[u.role] for g in self.gens])
        self.pad = pad = max([u.schedule.span for u in self.served] + [int(reach)])

        self.buf = np.zeros((R, pad + N + 1, 4))
        self.buf[:, : pad + 1, THETA] = theta0[:, None]
        self.log = TrialLog.empty(R, N, dt_s=p.dt_s, first_trial=trial.first_trial)
        self.log.reset[:, 0] = True

        self.theta = theta0.copy()
        self.omega = np.zeros(R)
        self.pilot_out = np.zeros(R)
        self.solo = np.repeat(np.array([a is None for a in assistants]), B)  # rows that never follow
        self.assist_out = np.where(self.solo, np.nan, 0.0)
        self.prob = np.full(R, np.nan)
        self.alarm = np.zeros(R, dtype=bool)
        self.assist_hist = np.zeros((R, N)) if self.helpers else None
        self.pilot_only = np.full(R, ACTOR_PILOT, dtype=np.int8)
        self.mixed = bool(self.helpers) and bool(self.solo.any())
        self.gate = crash_gate.gate if crash_gate is not None else GateParams()
        self.gated = crash_gate is not None and crash_gate.evaluate == "gated"
        self.safe_rad, self.danger_rad = np.radians(self.gate.safe_deg), np.radians(self.gate.danger_deg)

    def _engine_draws(self):
        """Every row's engine draws (`engine_draws`) under its own rule's parameters."""
        if len(self.rules) == 1:
            return engine_draws(self.p, self.trial, [g["engine"] for g in self.gens], self.n_steps)
        out = None
        for g in self.rules:
            mine = engine_draws(self.p, g.trial, [self.gens[r]["engine"] for r in g.rows], self.n_steps)
            if out is None:
                out = [np.empty((self.n_rows, *a.shape[1:])) for a in mine]
            for whole, part in zip(out, mine):
                whole[g.rows] = part
        return tuple(out)

    def window(self, s: Schedule, n: int, sel=slice(None)) -> np.ndarray:
        """Windows at step n of the rows `sel` (a slice or global indices), shape (rows, W, 4)."""
        idx = self.pad + n - s.offsets
        if isinstance(sel, slice):
            return self.buf[sel, idx, :]
        return self.buf[sel[:, None], idx[None, :], :]

    def _evaluate_held(self, u: Served, need: np.ndarray) -> None:
        """The output a lazy assistant would have given at its last update, for rows `need` (a mask
        over u.rows): the window as it was at that update step, which the history still holds."""
        rows = u.rows[need]
        self.assist_out[rows] = physics.clip_unit(u.act(self.window(u.schedule, u.updated_at, rows), rows))
        u.fresh[need] = True

    def step(self, n: int) -> None:
        trig = self.sense(n)
        d, actor = self.follow(n, trig)
        self.advance(n, d, actor, trig)

    def sense(self, n: int) -> np.ndarray:
        """Policies due at step n, the crash gate, and which rows are triggered."""
        pilot_out, assist_out = self.pilot_out, self.assist_out
        for u in self.pilots:
            if n % u.schedule.every == 0:
                pilot_out[u.sel] = physics.clip_unit(u.act(self.window(u.schedule, n, u.sel), u.rows))
        for u in self.helpers:
            if n % u.schedule.every == 0:
                u.updated_at = n
                if u.lazy:  # evaluated below, on the rows whose suggestion can be used
                    u.fresh[:] = False
                    u.claimed[:] = False
                    assist_out[u.sel] = np.nan
                else:
                    assist_out[u.sel] = physics.clip_unit(u.act(self.window(u.schedule, n, u.sel), u.rows))
        g = self.gate_user
        if g is not None and n % g.schedule.every == 0:
            if self.gated:
                ab = np.abs(self.theta)
                sel = np.flatnonzero((ab > self.safe_rad) & (ab <= self.danger_rad))
                prob = np.full(self.n_rows, np.nan)
                if sel.size:
                    prob[sel] = g.act(self.window(g.schedule, n, sel), sel)
            else:
                prob = np.asarray(g.act(self.window(g.schedule, n), self.all_rows), float)
            self.prob = prob
            self.alarm = prob > self.gate.threshold  # NaN (not evaluated) compares False
        trig = triggered(self.theta, self.alarm if g is not None else None, self.gate)
        if self.helpers:
            if self.lazy and trig.any():
                usable, soon = (self.usable(n, trig) if self.strict else trig), {}
                for u in self.lazy:
                    now = usable[u.rows]
                    need = now & ~u.fresh
                    if self.strict:
                        u.claimed |= now
                    if need.any():
                        left = u.schedule.every - (n - u.updated_at)  # steps left in this update interval
                        if self.strict and left > 1:  # one call for the rows that will probably need it later
                            if left not in soon:
                                soon[left] = self.soon(n, trig, left)
                            need |= soon[left][u.rows] & ~u.fresh
                        self._evaluate_held(u, need)
            self.assist_hist[:, n] = assist_out
        return trig

    def usable(self, n: int, trig: np.ndarray) -> np.ndarray:
        """Rows whose suggestion a_n their rule can execute, now or later (each follower's `usable`)."""
        return self._by_rule(lambda f, s: f.usable(n, trig[s], self.accept_u[s, n], self.tau[s, n]))

    def soon(self, n: int, trig: np.ndarray, steps: int) -> np.ndarray:
        """Rows whose suggestion may become usable within `steps` steps (each follower's `soon`)."""
        return self._by_rule(lambda f, s: f.soon(n, trig[s], self.tau[s, n], steps))

    def _by_rule(self, ask) -> np.ndarray:
        """A row mask put together from `ask(follower, its rows)` of each rule."""
        if len(self.rules) == 1:
            return ask(self.rules[0].follower, slice(None))
        out = np.zeros(self.n_rows, dtype=bool)
        for g in self.rules:
            out[g.sel] = ask(g.follower, g.sel)
        return out

    def follow(self, n: int, trig: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Executed deflection (clipped) and actor of step n by the follow rule."""
        if not self.helpers:
            return self.pilot_out, self.pilot_only
        if len(self.rules) == 1:
            f = self.rules[0].follower
            d, actor = f.execute(n, trig, self.pilot_out, self.assist_hist, self.accept_u[:, n], self.noise[:, n],
                                 self.tau[:, n])
            changed = actor is not f.pilot_only or f.pilot_noise
        else:  # each rule's follower on its own rows (it reads the assistant history by global row)
            d, actor = np.empty(self.n_rows), np.empty(self.n_rows, dtype=np.int8)
            for g in self.rules:
                s = g.sel
                d[s], actor[s] = g.follower.execute(n, trig[s], self.pilot_out[s], self.assist_hist,
                                                    self.accept_u[s, n], self.noise[s, n], self.tau[s, n])
            changed = True
        d = physics.clip_unit(d)
        if self.mixed and changed:  # solo cells: the pilot's own action
            d = np.where(self.solo, self.pilot_out, d)
            actor = np.where(self.solo, ACTOR_PILOT, actor).astype(np.int8)
        return d, actor

    def advance(self, n: int, d, actor, trig, pilot=None, assistant=None) -> np.ndarray:
        """Log step n (pilot/assistant: what to log instead of their outputs), step the physics,
        and reset the rows that crashed (returned as a mask)."""
        theta, omega = self.theta, self.omega
        destab = physics.is_destabilizing(theta, omega, d)
        self.log.record(n, theta, omega, d, actor, self.pilot_out if pilot is None else pilot,
                        self._logged_suggestions() if assistant is None else assistant, destab, self.prob, trig)
        theta, omega, crashed = physics.step(self.p, theta, omega, d)
        buf, k = self.buf, self.pad + n + 1
        buf[:, k, THETA] = theta
        buf[:, k, OMEGA] = omega
        buf[:, k, D] = d
        buf[:, k, DESTAB] = destab
        self.theta, self.omega = theta, omega
        if crashed.any():
            self._crash(n, crashed)
        return crashed

    def _logged_suggestions(self) -> np.ndarray:
        """The assistants' outputs as logged: under `usable`, NaN on rows evaluated only because
        they shared a call (`soon`) and not needed yet, so that a cell's log does not depend on the
        cells simulated with it."""
        if not self.strict:
            return self.assist_out
        out = self.assist_out
        for u in self.lazy:
            early = u.fresh & ~u.claimed  # the rows not evaluated are NaN already
            if early.any():
                if out is self.assist_out:
                    out = out.copy()
                out[u.rows[early]] = np.nan
        return out

    def _crash(self, n: int, crashed: np.ndarray) -> None:
        c = np.flatnonzero(crashed)
        N = self.n_steps
        for u in self.lazy:  # the held output must come from the pre-crash window, as when evaluated eagerly
            need = crashed[u.rows] & ~u.fresh
            if need.any() and n + 1 < N and (n + 1) % u.schedule.every != 0:
                self._evaluate_held(u, need)
        self.log.crash[c, n] = True
        theta = self.theta
        theta[c] = self.reset_pool[c, self.n_resets[c] % self.reset_pool.shape[1]]
        self.n_resets[c] += 1
        self.omega[c] = 0.0
        lo, hi = n + 2, self.pad + n + 2  # the next step's whole reach
        self.buf[c, lo:hi, :] = 0.0
        self.buf[c, lo:hi, THETA] = theta[c, None]
        if n + 1 < N:
            self.log.reset[c, n + 1] = True
        for g in self.rules:  # each follower indexes its trials by their place among its rule's rows
            mine = np.flatnonzero(np.isin(g.rows, c))
            if mine.size:
                g.follower.end_episode(mine)
        self.alarm[c] = False
        for u in self.served:
            mine = c[u.mask[c]]
            if mine.size:
                u.policy.on_crash(mine)
