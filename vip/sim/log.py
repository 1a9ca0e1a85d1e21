"""Per-step trial log: one row per 5-ms physics step, no extra reset rows.

Row n of a trial holds the state θ_n, ω_n at t_n = n·dt (before the step), the deflection
executed during [t_n, t_n + dt] and who chose it, the raw pilot and assistant outputs, whether the
executed deflection was destabilizing at that state, the crash probability (NaN where the crash
predictor was not evaluated or there is none), whether assistance was triggered, `reset` (the
state is a fresh start/reset state) and `crash` (the step ended beyond the crash boundary; the next
row is the reset state). Angles in degrees and deg/s in the frame, as in the published logs.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

COLUMNS = (
    "trial", "step", "t_s", "theta_deg", "omega_deg_s", "d", "actor", "pilot_action",
    "assistant_action", "destabilizing", "crash_prob", "triggered", "reset", "crash",
)


@dataclass
class TrialLog:
    dt_s: float
    theta_rad: np.ndarray
    omega_rad_s: np.ndarray
    d: np.ndarray
    actor: np.ndarray
    pilot_action: np.ndarray
    assistant_action: np.ndarray
    destabilizing: np.ndarray
    crash_prob: np.ndarray
    triggered: np.ndarray
    reset: np.ndarray
    crash: np.ndarray
    first_trial: int = 0

    @classmethod
    def empty(cls, n_trials: int, n_steps: int, dt_s: float, first_trial: int = 0) -> "TrialLog":
        # time-major in memory (order F): the engine writes one step of every trial at a time, a
        # contiguous column; in row-major order each such write touched one cache line per trial
        # (~50× slower at the grid's 2000 rows)
        f = lambda dtype: np.zeros((n_trials, n_steps), dtype=dtype, order="F")  # noqa: E731
        return cls(dt_s, f(float), f(float), f(float), f(np.int8), f(float), f(float), f(bool),
                   f(float), f(bool), f(bool), f(bool), first_trial)

    @property
    def n_trials(self) -> int:
        return self.theta_rad.shape[0]

    @property
    def n_steps(self) -> int:
        return self.theta_rad.shape[1]

    def record(self, n, theta, omega, d, actor, pilot, assistant, destab, prob, trig) -> None:
        self.theta_rad[:, n] = theta
        self.omega_rad_s[:, n] = omega
        self.d[:, n] = d
        self.actor[:, n] = actor
        self.pilot_action[:, n] = pilot
        self.assistant_action[:, n] = assistant
        self.destabilizing[:, n] = destab
        self.crash_prob[:, n] = prob
        self.triggered[:, n] = trig

    def to_frame(self) -> pd.DataFrame:
        """Long frame, one row per (trial, step), columns `COLUMNS`."""
        B, N = self.theta_rad.shape
        step = np.tile(np.arange(N), B)
        return pd.DataFrame({
            "trial": np.repeat(np.arange(B) + self.first_trial, N),
            "step": step,
            "t_s": step * self.dt_s,
            "theta_deg": np.degrees(self.theta_rad).ravel(),
            "omega_deg_s": np.degrees(self.omega_rad_s).ravel(),
            "d": self.d.ravel(),
            "actor": self.actor.ravel(),
            "pilot_action": self.pilot_action.ravel(),
            "assistant_action": self.assistant_action.ravel(),
            "destabilizing": self.destabilizing.ravel(),
            "crash_prob": self.crash_prob.ravel(),
            "triggered": self.triggered.ravel(),
            "reset": self.reset.ravel(),
            "crash": self.crash.ravel(),
        })

    def save(self, path, frame: pd.DataFrame | None = None) -> None:
        """Compressed parquet (zstd) of `to_frame()`, without dictionary encoding: float columns
        barely repeat, so the dictionaries only cost time (a 30-trial log: 0.08 → 0.04 s, and
        a fifth smaller). `frame`: that frame, when the caller has made it already (a cell's
        metrics are computed from it; making it again costs ~7 ms per 30-trial cell)."""
        (self.to_frame() if frame is None else frame).to_parquet(path, compression="zstd", index=False,
                                                                 use_dictionary=False)


def load_frame(path) -> pd.DataFrame:
    return pd.read_parquet(path)
