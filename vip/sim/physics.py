"""Batched VIP physics: θ̈ = k_g·sin θ − k_s·θ − k_b·θ̇, joystick as a per-step velocity kick.

One step of `dt_s` (5 ms by default) for a whole batch of trials at once:

1. zero-input drift (PyVIP artefact, off by default): where d == 0 exactly, θ is pushed
   `zero_input_drift_rad` away from upright (REF: 0.01 rad per step);
2. joystick kick: ω += joystick_gain_rad_s2 · dt_s · d  (REF: 0.1 rad/s per 5-ms step = 20 rad/s²);
3. the passive ODE over dt_s with one classical RK4 step (error ~1e-12 rad per step at 5 ms;
   checked against `solve_ivp` in the tests).

Angles in radians, velocities in rad/s, d dimensionless in [−1, 1] with the VIP sign
(positive d increases ω). Crash when |θ| ≥ crash_angle_deg after the step.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PhysicsParams:
    """Constants of one physics preset (see conf/physics/*.yaml for their sources)."""

    name: str = "pyvip"
    k_gravity_rad_s2: float = 7.35075
    k_spring_s2: float = 0.0
    k_damping_s: float = 0.0
    joystick_gain_rad_s2: float = 20.0
    zero_input_drift_rad: float = 0.0
    crash_angle_deg: float = 60.0
    # Kinematic limits of a rate-limited device (the MARS: |φ̈| ≤ 180 °/s², |φ̇| ≤ 300 °/s,
    # Panic et al. 2015); 0 = unlimited, as in the VIP.
    accel_limit_rad_s2: float = 0.0
    velocity_limit_rad_s: float = 0.0
    reset_min_rad: float = 0.125
    reset_max_rad: float = 0.25
    dt_s: float = 0.005

    @property
    def crash_angle_rad(self) -> float:
        return math.radians(self.crash_angle_deg)

    @property
    def steps_per_second(self) -> int:
        return int(round(1.0 / self.dt_s))


def accel(p: PhysicsParams, theta: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Passive angular acceleration (rad/s²)."""
    a = p.k_gravity_rad_s2 * np.sin(theta)
    if p.k_spring_s2:
        a -= p.k_spring_s2 * theta
    if p.k_damping_s:
        a -= p.k_damping_s * omega
    return a


def clip_unit(x: np.ndarray) -> np.ndarray:
    """Clip to [−1, 1] (two ufuncs: several times cheaper than np.clip on small arrays)."""
    return np.minimum(np.maximum(x, -1.0), 1.0)


def apply_joystick(p: PhysicsParams, theta: np.ndarray, omega: np.ndarray, d: np.ndarray):
    """Instantaneous effect of the executed deflection d at the start of a step."""
    if p.zero_input_drift_rad != 0.0:
        push = np.where(np.sin(theta) >= 0, 1.0, -1.0) * p.zero_input_drift_rad
        theta = np.where(d == 0.0, theta + push, theta)
    omega = omega + (p.joystick_gain_rad_s2 * p.dt_s) * d
    return theta, omega


def integrate(p: PhysicsParams, theta: np.ndarray, omega: np.ndarray, dt: float | None = None):
    """One RK4 step of the passive ODE (no joystick term) over dt seconds."""
    h = p.dt_s if dt is None else dt
    k1t, k1w = omega, accel(p, theta, omega)
    k2t = omega + 0.5 * h * k1w
    k2w = accel(p, theta + 0.5 * h * k1t, k2t)
    k3t = omega + 0.5 * h * k2w
    k3w = accel(p, theta + 0.5 * h * k2t, k3t)
    k4t = omega + h * k3w
    k4w = accel(p, theta + h * k3t, k4t)
    theta_new = theta + (h / 6.0) * (k1t + 2 * k2t + 2 * k3t + k4t)
    omega_new = omega + (h / 6.0) * (k1w + 2 * k2w + 2 * k3w + k4w)
    return theta_new, omega_new


def step(p: PhysicsParams, theta: np.ndarray, omega: np.ndarray, d: np.ndarray):
    """Advance every trial of the batch by one physics step; returns (θ, ω, crashed)."""
    if p.accel_limit_rad_s2 or p.velocity_limit_rad_s:
        return limited_step(p, theta, omega, d)
    theta, omega = apply_joystick(p, theta, omega, d)
    theta, omega = integrate(p, theta, omega)
    crashed = np.abs(theta) >= p.crash_angle_rad
    return theta, omega, crashed


def limited_step(p: PhysicsParams, theta: np.ndarray, omega: np.ndarray, d: np.ndarray):
    """One step of a rate-limited device: the total acceleration (passive + joystick) is clipped
    to ±accel_limit_rad_s2 and the velocity to ±velocity_limit_rad_s (semi-implicit Euler over
    dt_s; a 0 limit is no limit). Why: on such a device a fall builds up over a second or more
    instead of a few hundred ms, which is what makes crashes visible 800 ms ahead."""
    theta, _ = apply_joystick(p, theta, omega, d)  # only its zero-input drift; the joystick acts through a
    a = accel(p, theta, omega) + p.joystick_gain_rad_s2 * d
    if p.accel_limit_rad_s2:
        a = np.minimum(np.maximum(a, -p.accel_limit_rad_s2), p.accel_limit_rad_s2)
    omega = omega + p.dt_s * a
    if p.velocity_limit_rad_s:
        omega = np.minimum(np.maximum(omega, -p.velocity_limit_rad_s), p.velocity_limit_rad_s)
    theta = theta + p.dt_s * omega
    return theta, omega, np.abs(theta) >= p.crash_angle_rad


def draw_reset_theta(p: PhysicsParams, rng: np.random.Generator, size=None) -> np.ndarray:
    """Reset angle: |θ₀| uniform in [reset_min_rad, reset_max_rad], random sign; ω₀ = 0.

    This is REF's rule (θ₀ = (1 + U₁)·sign(U₂ − ½)·ipoff/2 with ipoff = 0.25 rad → 7.16°–14.32°).
    """
    mag = rng.uniform(p.reset_min_rad, p.reset_max_rad, size=size)
    sign = np.where(rng.uniform(size=size) < 0.5, -1.0, 1.0)
    return sign * mag


def is_destabilizing(theta: np.ndarray, omega: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Paper definition: a non-zero deflection whose sign equals that of θ and of ω."""
    return (d * theta > 0) & (d * omega > 0)  # same sign as θ and as ω (so d, θ, ω all ≠ 0)
