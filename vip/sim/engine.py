"""Lockstep co-performance loop over a batch of B trials of one cell, or of several cells at once.

Simulated time only: one iteration is one physics step of dt_s (5 ms); a 30-s trial is 6000
steps; the loop never reads a clock. Every policy is called once per update for the whole batch,
at its own `sample_rate_hz`, and its output is held in between. Each step is the co-performance
kernel's (`vip.sim.coperf.CoPerformance.step`), in its order: policies due (pilots, assistants —
a pure one only where its suggestion can be used, `trial.assistant_evaluate: usable` — and the
crash predictor, gated as `CrashGate.evaluate` says) → triggered (`vip.sim.trigger`) → the follow
rule → clip → destabilizing flag → `TrialLog.record` → physics step → history append → on a
crash: log, reset, end of the suggestion episode, policies' `on_crash`, history reset. The real-time
loop (`vip.play.realtime`) runs the same kernel, one trial at a time.

`simulate` runs one cell; `simulate_cells` runs C cells (a pilot and an assistant or None per
cell) in the same loop, calling each distinct policy object once per update for the rows of all
the cells it appears in, and the crash predictor once for all rows. A call of a small network
costs far more per row on 3 rows than on dozens, so batching the cells of a grid — every cell of
a pilot through one pilot call, every cell of an assistant through one assistant call — is what
makes a grid fast. Each cell's log is the one `simulate` gives for that cell alone: exactly for
numpy policies; a torch network may differ in the last float32 bit between batch sizes (~1e-7),
which the dynamics then carry on.
"""
from __future__ import annotations

from dataclasses import fields
from typing import Sequence

import numpy as np

from vip.sim import physics
from vip.sim.coperf import CoPerformance, CrashGate, TrialParams, engine_draws, trial_generators
from vip.sim.log import TrialLog
from vip.sim.policy import Policy

__all__ = ["CrashGate", "TrialParams", "engine_draws", "simulate", "simulate_cells", "trial_generators"]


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
    trial: TrialParams | Sequence[TrialParams],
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

    `trial` is one TrialParams for every cell, or one per cell: cells may then differ in the
    pilot-response rule (acceptance, delay, noise, `follow`; `vip.sim.coperf.SHARED_TRIAL_FIELDS`
    must agree), each rule's rows with their own follower and engine draws, so the cells of
    several rules share the policies' calls — and, until a suggestion is executed, their windows.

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
    k = CoPerformance(physics_params, trial, pilots, assistants, crash_gate)
    step = k.step
    for n in range(k.n_steps):
        step(n)
    if stats is not None:  # where the time went (seconds of `act` calls per role): benchmarks read it
        for role in ("pilot", "assistant", "crash_predictor"):
            mine = [u for u in k.served if u.role == role]
            stats[f"net_{role}_s"] = sum(u.seconds for u in mine)
            stats[f"net_{role}_calls"] = sum(u.calls for u in mine)
            stats[f"net_{role}_rows"] = sum(u.rows_evaluated for u in mine)
    B = k.trial.n_trials
    return [_cell_log(k.log, slice(c * B, (c + 1) * B)) for c in range(C)]


def _cell_log(log: TrialLog, sl: slice) -> TrialLog:
    """The rows `sl` of a multi-cell log as that cell's own TrialLog."""
    arrays = {f.name: getattr(log, f.name)[sl] for f in fields(TrialLog)
              if isinstance(getattr(log, f.name), np.ndarray)}
    return TrialLog(dt_s=log.dt_s, first_trial=log.first_trial, **arrays)
