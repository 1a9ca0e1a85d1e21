"""Who holds the joystick: a person (pygame joystick axis or arrow keys) or a simulated person.

Every device answers `deflection(n, cue)` for physics step n (VIP sign: positive pushes the
pendulum to the right, d ∈ [−1, 1]); `cue` is the arrow on screen at that step (−1, 0, +1).

* `DeviceInput`: pygame events, read once per rendered frame (`handle`). Joystick axis `axis`
  (left negative) with |x| < `dead_zone` → 0, or the arrow keys (LEFT −1, RIGHT +1, both or
  none 0); a held key wins over the stick. With the dummy video driver no joystick exists, and
  synthetic JOYAXISMOTION / KEYDOWN / KEYUP events drive it exactly as a device would.
* `PolicyInput`: a synthetic person or digital twin at the joystick for simulated sessions. It
  senses the state through the engine's windows at its own rate (the kernel's history,
  `vip.sim.coperf`), and reacts to a cue by the engine's lagged suggestion rule
  (`vip.sim.trigger.SuggestionFollower`: after a reaction delay τ it pushes in the cue's direction
  with probability `acceptance_prob` per step, with magnitude `cue_deflection` plus uniform noise;
  delay, acceptance and noise are the trial's follow settings). A cue carries a direction only, so
  the magnitude is the person's. The same dead zone as the physical stick applies. Under
  `execute: lagged | onset | ref` the real-time loop flies its `policy` itself, by the engine's rule.
"""
from __future__ import annotations

import numpy as np

from vip.sim.coperf import Schedule
from vip.sim.trigger import SuggestionFollower


class DeviceInput:
    """Joystick axis or arrow keys, from pygame events."""

    def __init__(self, axis: int = 0, dead_zone: float = 0.1, use_joystick: bool = True):
        import pygame

        self.pg = pygame
        self.axis = int(axis)
        self.dead_zone = float(dead_zone)
        self.axis_value = 0.0
        self.left = self.right = False
        self.stick = None
        if use_joystick:
            pygame.joystick.init()
            if pygame.joystick.get_count() > 0:
                self.stick = pygame.joystick.Joystick(0)
                self.stick.init()

    def span(self, dt_s: float) -> int:
        return 1

    def start(self, kernel) -> None:
        pass

    def on_crash(self) -> None:
        pass

    def handle(self, events) -> None:
        pg = self.pg
        for e in events:
            if e.type in (pg.KEYDOWN, pg.KEYUP):
                down = e.type == pg.KEYDOWN
                if e.key == pg.K_LEFT:
                    self.left = down
                elif e.key == pg.K_RIGHT:
                    self.right = down
            elif e.type == pg.JOYAXISMOTION and e.axis == self.axis:
                self.axis_value = float(e.value)
        if self.stick is not None:
            self.axis_value = float(self.stick.get_axis(self.axis))

    def value(self) -> float:
        if self.left or self.right:
            return float(self.right) - float(self.left)
        v = self.axis_value
        return 0.0 if abs(v) < self.dead_zone else float(np.clip(v, -1.0, 1.0))

    def deflection(self, n: int, cue: int) -> float:
        return self.value()


class PolicyInput:
    """A Policy (synthetic human, PD or twin pilot) playing the person."""

    def __init__(self, policy, cue_deflection: float = 0.5, dead_zone: float = 0.1):
        self.policy = policy
        self.cue_deflection = float(cue_deflection)
        self.dead_zone = float(dead_zone)
        self.rows = np.arange(1)

    def start(self, kernel) -> None:
        """Per trial (`kernel`: its one-row `vip.sim.coperf.CoPerformance`): the person's own
        stream is the trial's pilot stream (common random numbers)."""
        t, n_steps, dt_s = kernel.trial, kernel.n_steps, kernel.p.dt_s
        rng = kernel.gens[0]["pilot"]
        self.policy.reset(1, [rng])
        self.sched = Schedule(self.policy, dt_s)
        self.history = kernel
        follow_rng = np.random.default_rng(rng.integers(2 ** 63))
        self.accept_u = follow_rng.uniform(size=n_steps)
        self.exec_noise = follow_rng.uniform(-t.execution_noise, t.execution_noise, size=n_steps)
        self.tau = t.reaction_delay_s + follow_rng.uniform(-t.reaction_delay_jitter_s, t.reaction_delay_jitter_s,
                                                           size=n_steps)
        self.cues = np.zeros((1, n_steps))
        self.follower = SuggestionFollower(1, t.acceptance_prob, dt_s)
        self.own = np.zeros(1)

    def span(self, dt_s: float) -> int:
        """History rows its windows reach back."""
        return Schedule(self.policy, dt_s).span

    def handle(self, events) -> None:
        pass

    def on_crash(self) -> None:
        self.policy.on_crash(self.rows)
        self.follower.end_episode(self.rows)

    def deflection(self, n: int, cue: int) -> float:
        if self.sched.due(n):
            a = float(np.asarray(self.policy.act(self.history.window(self.sched, n), self.rows), float)[0])
            self.own = np.array([min(max(a, -1.0), 1.0)])
        if cue == 0:  # no cue: the follower's episode ends and the person acts on their own
            self.follower.prev_triggered[:] = False
            v = float(self.own[0])
        else:
            self.cues[0, n] = self.cue_deflection * (1.0 if cue > 0 else -1.0)
            d, _ = self.follower.execute(n, np.array([True]), self.own, self.cues, self.accept_u[n:n + 1],
                                         self.exec_noise[n:n + 1], self.tau[n:n + 1])
            v = min(max(float(d[0]), -1.0), 1.0)
        return 0.0 if abs(v) < self.dead_zone else v
