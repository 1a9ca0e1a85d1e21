"""Gymnasium environment `vip/Balance-v0`: the VIP balancing task for RL assistants.

Registered on import of `vip.envs`. It is the engine's physics (`vip.sim.physics`, the `pyvip`
preset by default, any preset by keyword) seen at 50 Hz, the rate of the MARS data the imitation
assistants learn from and of REF's RL envs:

* control step `control_dt_s` = 0.02 s: one action held over 4 physics steps of 5 ms (the
  engine's own integrator and joystick kick, so a policy trained here meets the same dynamics
  as an assistant in `vip.sim.engine`);
* observation [cos θ, sin θ, ω] (float32; θ in rad, ω in rad/s, clipped to ±omega_limit_rad_s
  only in the observation, a bound the dynamics cannot reach inside ±60°);
* action Box(−1, 1, (1,)): the deflection d in the VIP sign (positive d increases ω);
* reward, the paper's Eq. 1, from the state before the step (as REF): 0 while |θ| ≤ 30°, else
  −(θ² + 0.1·ω² + 0.01·d²) in radians (REF's `pendulum_penalizeDeflection`);
* start θ ~ U(±60°), ω ~ U(±300 °/s) (REF's "full random" start), from the env's seeded
  generator, so equal seeds give equal episodes;
* termination when the physics reports a crash (|θ| ≥ crash angle, 60° in both presets), or
  with `on_crash="restart"` a new start inside the same episode, as in the engine's trials (a
  fixed horizon: an adversarial learner's reward cannot then be earned by ending episodes);
  truncation after `max_episode_steps` control steps (1500 = 30 s). REF used a wall-clock timer
  shared across episodes instead; a step count keeps training independent of machine speed.
Every step's `info` carries `crashed` (bool), which the training curves count per episode.
"""
from __future__ import annotations

import math
from typing import Mapping

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from vip.config import physics_from
from vip.sim import physics

ENV_ID = "vip/Balance-v0"


class BalanceEnv(gym.Env):
    """Balance the VIP upright from a random start (see the module docstring)."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        physics_preset: str | Mapping | physics.PhysicsParams | None = None,
        control_dt_s: float = 0.02,
        max_episode_steps: int = 1500,
        reset_theta_deg: float = 60.0,
        reset_omega_deg_s: float = 300.0,
        safe_theta_deg: float = 30.0,
        omega_cost: float = 0.1,
        deflection_cost: float = 0.01,
        omega_limit_rad_s: float = 20.0,
        on_crash: str = "terminate",
    ):
        self.params = physics_from(physics_preset)
        self.substeps = int(round(control_dt_s / self.params.dt_s))
        if self.substeps < 1 or not math.isclose(self.substeps * self.params.dt_s, control_dt_s, rel_tol=1e-9):
            raise ValueError(f"control_dt_s={control_dt_s} is not a whole number of physics steps "
                             f"of {self.params.dt_s} s")
        self.control_dt_s = float(control_dt_s)
        self.max_episode_steps = int(max_episode_steps)
        self.reset_theta_rad = math.radians(reset_theta_deg)
        self.reset_omega_rad_s = math.radians(reset_omega_deg_s)
        self.safe_theta_rad = math.radians(safe_theta_deg)
        self.omega_cost = float(omega_cost)
        self.deflection_cost = float(deflection_cost)
        self.omega_limit_rad_s = float(omega_limit_rad_s)
        if on_crash not in ("terminate", "restart"):
            raise ValueError(f"on_crash={on_crash!r} is invalid: expected terminate or restart")
        self.on_crash = on_crash
        high = np.array([1.0, 1.0, self.omega_limit_rad_s], dtype=np.float32)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.theta_rad = 0.0
        self.omega_rad_s = 0.0
        self.steps = 0

    def _obs(self) -> np.ndarray:
        w = min(max(self.omega_rad_s, -self.omega_limit_rad_s), self.omega_limit_rad_s)
        return np.array([math.cos(self.theta_rad), math.sin(self.theta_rad), w], dtype=np.float32)

    def reward(self, theta_rad: float, omega_rad_s: float, d: float) -> float:
        """Eq. 1: 0 inside ±safe_theta, else −(θ² + 0.1 ω² + 0.01 d²) with θ wrapped to [−π, π)."""
        theta = (theta_rad + math.pi) % (2 * math.pi) - math.pi
        if abs(theta) <= self.safe_theta_rad:
            return 0.0
        return -(theta ** 2 + self.omega_cost * omega_rad_s ** 2 + self.deflection_cost * d ** 2)

    def _draw_start(self) -> None:
        self.theta_rad = float(self.np_random.uniform(-self.reset_theta_rad, self.reset_theta_rad))
        self.omega_rad_s = float(self.np_random.uniform(-self.reset_omega_rad_s, self.reset_omega_rad_s))

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._draw_start()
        self.steps = 0
        return self._obs(), {}

    def advance(self, theta_rad: np.ndarray, omega_rad_s: np.ndarray, d: np.ndarray):
        """One control step of this env's dynamics for a batch of states: (θ, ω, crashed).

        A crashed row stays where it crashed. Used by `step` and to replay recorded expert
        actions through the same dynamics the learner meets (vip.training.rl)."""
        theta = np.array(theta_rad, dtype=np.float64)
        omega = np.array(omega_rad_s, dtype=np.float64)
        d = np.clip(np.asarray(d, dtype=np.float64), -1.0, 1.0)
        crashed = np.zeros(theta.shape, dtype=bool)
        for _ in range(self.substeps):
            live = ~crashed
            t, w, c = physics.step(self.params, theta[live], omega[live], d[live])
            theta[live], omega[live] = t, w
            crashed[live] = c
        return theta, omega, crashed

    def step(self, action):
        d = float(np.clip(np.asarray(action, dtype=np.float64).reshape(-1)[0], -1.0, 1.0))
        reward = self.reward(self.theta_rad, self.omega_rad_s, d)
        theta, omega, c = self.advance(np.array([self.theta_rad]), np.array([self.omega_rad_s]), np.array([d]))
        crashed = bool(c[0])
        self.theta_rad, self.omega_rad_s = float(theta[0]), float(omega[0])
        self.steps += 1
        terminated = crashed
        if crashed and self.on_crash == "restart":  # as the engine's trials: a new start, same episode
            self._draw_start()
            terminated = False
        truncated = not terminated and self.steps >= self.max_episode_steps
        return self._obs(), float(reward), terminated, truncated, {"crashed": crashed}


if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="vip.envs:BalanceEnv")
