"""Convert a trial CSV of the reference implementation (HITL-VIP's PyVIP) to the engine's log.

REF writes one row per frame (one 5-ms physics step) holding θ and ω AFTER that frame's
integration, plus an initial row (θ₀, ω = 0, d = 0) and, after every crash, an extra reset row
(the new θ₀, ω = 0, d = 0); `action_made_by` is 0 on exactly those rows, and `time` is
accumulated wall time. The engine's log (`vip.sim.log.COLUMNS`) has one row per step n holding
the state BEFORE step n and the deflection executed during it, with `reset` / `crash` flags
instead of extra rows. So REF frame k becomes row k − 1 with the state of REF's previous row
(the post-integration state of frame k − 1, or the initial/reset state) and frame k's own d,
actors, outputs and flags.

The row conventions therefore differ in three places, and so does every mean over rows:

* initial row and reset rows: REF's have d = 0 and no deflection; here they are only the state
  of the next step (`reset` True), so their d = 0 entries are gone;
* crash-frame state: REF logs the beyond-boundary state a crashed frame ended in, then the
  reset row; here the crashed step's row keeps its pre-step state (`crash` True) and the next
  row is the reset state, so the beyond-boundary state is never a row;
* the last frame's end state is not a row either (no step starts from it).

A file with F frames and C crashes has F + C + 1 REF rows and F rows here: C + 1 d-entries
(all 0, destabilizing flag 0) and C + 1 states (the C crash-frame states and the last one) are
in REF's means and not in ours. The engine's convention is kept because the metrics count
steps, each with the state its deflection was chosen at, and a reset row is no step.

`t_s` is physics time (step · dt_s): REF's physics is frame-locked at 5 ms per frame, while its
`time` column is wall time that only reflects the machine's frame rate. Angles stay in degrees
and deg/s, d keeps the VIP sign (positive d increases ω), as in both formats. REF's
`destabilizing_actions` flag is kept as logged (REF evaluates it after the joystick kick; see
`vip.metrics`); REF's zeros for a missing assistant or predictor stay zeros.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

from vip.data.loaders import DataError
from vip.sim.log import COLUMNS
from vip.sim.physics import PhysicsParams

# REF's trial CSV columns (HITL-VIP python_vip/vip.py), in file order.
REF_COLUMNS = (
    "time", "angular position", "angular velocity", "joystick deflection", "action_made_by",
    "pilot_actions", "assistant_actions", "destabilizing_actions", "crash_probabilities",
    "is_crash_condition_triggered",
)
REF_NO_ACTION = 0  # action_made_by of the initial row and of every reset row

# The physics REF's logs were made under: the pyvip preset with PyVIP's zero-input drift on
# (θ pushed 0.01 rad away from upright on every step with d == 0 exactly).
REF_PHYSICS = replace(PhysicsParams(), zero_input_drift_rad=0.01)


def read_ref_trial(path, trial: int = 0, dt_s: float = REF_PHYSICS.dt_s) -> pd.DataFrame:
    """One REF trial CSV as an engine log frame (columns `vip.sim.log.COLUMNS`, trial `trial`).

    Raises `DataError` if a column is missing, the first row is not REF's initial row, or two
    rows without an action follow each other (a reset row must follow a frame)."""
    path = Path(path)
    raw = pd.read_csv(path)
    missing = [c for c in REF_COLUMNS if c not in raw.columns]
    if missing:
        raise DataError(path, None, missing[0], "missing column of REF's trial log")
    no_action = raw["action_made_by"].to_numpy() == REF_NO_ACTION
    if len(raw) < 2 or not no_action[0]:
        raise DataError(path, 2, "action_made_by", "the first row must be REF's initial row (0)")
    if np.any(no_action[1:] & no_action[:-1]):
        bad = int(np.flatnonzero(no_action[1:] & no_action[:-1])[0]) + 1
        raise DataError(path, bad + 2, "action_made_by", "a reset row must follow a frame")
    frame = np.flatnonzero(~no_action)  # REF rows of the frames; the state before each is row − 1
    before = frame - 1
    ends_in_reset = np.zeros(len(raw), dtype=bool)
    ends_in_reset[:-1] = no_action[1:]
    n = frame.size
    col = lambda name, rows: raw[name].to_numpy()[rows]  # noqa: E731
    out = pd.DataFrame({
        "trial": np.full(n, trial, dtype=np.int64),
        "step": np.arange(n),
        "t_s": np.arange(n) * dt_s,
        "theta_deg": col("angular position", before).astype(float),
        "omega_deg_s": col("angular velocity", before).astype(float),
        "d": col("joystick deflection", frame).astype(float),
        "actor": col("action_made_by", frame).astype(np.int8),
        "pilot_action": col("pilot_actions", frame).astype(float),
        "assistant_action": col("assistant_actions", frame).astype(float),
        "destabilizing": col("destabilizing_actions", frame).astype(bool),
        "crash_prob": col("crash_probabilities", frame).astype(float),
        "triggered": col("is_crash_condition_triggered", frame).astype(bool),
        "reset": no_action[before],
        "crash": ends_in_reset[frame],
    })
    return out[list(COLUMNS)]
