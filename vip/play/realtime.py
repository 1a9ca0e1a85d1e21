"""One interactive trial: physics at 200 Hz locked to the clock, a person at the joystick.

Why locked to the clock: REF advanced 5 ms of physics per rendered frame at ≈ 43.5 frames/s, so
its participants balanced a pendulum running at ≈ 0.22× real time. Here each rendered frame runs
as many 5-ms physics steps as the clock says are due,
`floor(time_scale · (now − start − paused) / dt) − steps done`, so after t seconds of (unpaused)
clock time the physics has advanced round(time_scale · t / dt) steps ± one frame, whatever the
frame rate. `time_scale` is pendulum seconds per clock second: 1 (real time) shows people the
true dynamics; a value below 1 reproduces a slowed pace such as REF's (≈ 0.2175). The clock is
injected (`vip.play.clock`): the wall clock for people, a simulated one for tests and simulated
sessions. A frame that takes too long is caught up in one go up to `max_steps_per_frame`; beyond
that the lock slips and the slip (clock seconds) is recorded in the trial's metadata, with
`time_scale`. Pauses (crash prompts) are excluded from trial time.

Within a frame, per step n (the engine's order, `vip.sim.engine`):
1. the crash predictor (if any) at its own rate, gated as in the engine (only where it can change
   the decision, 12° < |θ| ≤ 15°), and the assistant at its own rate; outputs held between updates;
2. triggered = the engine's rule (`vip.sim.trigger.triggered`);
3. the cue: in `assisted` trials the arrow sign(assistant output) while triggered; in a catch
   trial, each frame with probability `catch_prob` a random arrow instead, regardless of the
   trigger (REF `--catch_trial`);
4. the person's deflection for step n (`vip.play.input`), held over the frame for a device;
5. executed d: `solo`/`assisted` — the person's input, unchanged (actor 4 while a cue is shown,
   else 1: REF's human-pilot rule); `coaching` — the assistant flies (actor 1) and the person
   pushes toward the direction they think right: where the person's input is non-zero and its
   sign differs from the model's, the step is a *disagreement* (logged as `triggered`), d is the
   model's magnitude in the person's direction (REF HITL mode; `coaching_execute: model` keeps
   the model's action), and at each model update in disagreement the model's input window and
   both actions are stored for fine-tuning;
6. one physics step; on a crash the state is reset (engine streams) and, if asked, the person is
   prompted to press space.

Logged: the engine's per-step schema (`vip.sim.log.TrialLog`; pilot_action = the person's input,
or the model's action in coaching; assistant_action = the assistant's output, or the person's
input in coaching), plus per-step cues (arrow shown, catch flag).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np
import pandas as pd

from vip.play.events import is_quit, is_space
from vip.play.history import History, Schedule
from vip.sim import physics
from vip.sim.engine import trial_generators
from vip.sim.log import TrialLog
from vip.sim.trigger import ACTOR_PILOT, GateParams, triggered

ACTOR_HUMAN_CUED = 4  # REF: the human pilot acting while an arrow is shown
MODES = ("solo", "assisted", "coaching")


class SessionInterrupted(RuntimeError):
    """The participant (or operator) closed the window or pressed Escape."""


def check_time_scale(value) -> float:
    """`play.time_scale` as a float, or a one-line error: a pace of 0 or less never ends a trial."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > 0
    if not ok:
        raise ValueError(f"play.time_scale={value!r} is invalid: expected a number > 0 "
                         "(pendulum seconds per clock second; 1 = real time)")
    return float(value)


@dataclass(frozen=True)
class TrialSpec:
    """One interactive trial (config `play.*` and the study's task entries)."""

    mode: str = "solo"
    duration_s: float = 30.0
    seed: int = 0
    trial_index: int = 0
    catch: bool = False
    catch_prob: float = 0.5
    fps: float = 60.0
    pause_on_crash: bool = True
    prompts: bool = True
    coaching_execute: str = "human_direction"  # | model
    max_steps_per_frame: int = 40
    time_scale: float = 1.0  # pendulum seconds per clock second

    def __post_init__(self):
        check_time_scale(self.time_scale)
        if self.mode not in MODES:
            raise ValueError(f"mode={self.mode!r} is invalid: expected one of {', '.join(MODES)}")
        if self.coaching_execute not in ("human_direction", "model"):
            raise ValueError(f"coaching_execute={self.coaching_execute!r} is invalid: "
                             "expected 'human_direction' or 'model'")


@dataclass
class TrialResult:
    log: TrialLog
    cues: pd.DataFrame
    disagreements: dict
    meta: dict = field(default_factory=dict)


def _sign(x: float) -> int:
    return 1 if x > 0 else (-1 if x < 0 else 0)


class RealtimeTrial:
    """Runs one `TrialSpec` with a person (`human`), an assistant and a crash gate (optional)."""

    def __init__(self, physics_params: physics.PhysicsParams, spec: TrialSpec, human, clock, events,
                 display=None, assistant=None, crash_predictor=None, gate: GateParams = GateParams()):
        if spec.mode in ("assisted", "coaching") and assistant is None:
            raise ValueError(f"a {spec.mode} trial needs an assistant")
        self.p, self.spec, self.human, self.clock = physics_params, spec, human, clock
        self.events, self.display = events, display
        self.assistant, self.crash_predictor, self.gate = assistant, crash_predictor, gate

    # -- prompts ------------------------------------------------------------------------------
    def _pump(self, waiting_s: float | None = None) -> list:
        evs = self.events.get(self.clock.now(), waiting_s)
        pg = getattr(self.events, "pg", None)
        if pg is not None and any(is_quit(pg, e) for e in evs):
            raise SessionInterrupted("window closed or Escape pressed")
        return evs

    def wait_for_space(self, lines) -> float:
        """Show `lines` until SPACE; returns the seconds waited (excluded from trial time)."""
        if not self.spec.prompts:
            return 0.0
        t0 = self.clock.now()
        pg = self.events.pg
        while True:
            if self.display is not None:
                self.display.message(lines)
            evs = self._pump(waiting_s=self.clock.now() - t0)
            if any(is_space(pg, e) for e in evs):
                return self.clock.now() - t0
            self.clock.sleep(1.0 / self.spec.fps)

    # -- the loop -----------------------------------------------------------------------------
    def run(self, start_prompt: str | None = None) -> TrialResult:
        p, spec = self.p, self.spec
        dt = p.dt_s
        N = int(round(spec.duration_s / dt))
        gens = trial_generators(spec.seed, spec.trial_index)
        e = gens["engine"]
        theta0 = float(physics.draw_reset_theta(p, e))
        n_pool = N // 10 + 10
        reset_pool = physics.draw_reset_theta(p, e, size=n_pool)
        cue_rng = np.random.default_rng(np.random.SeedSequence(entropy=int(spec.seed),
                                                               spawn_key=(int(spec.trial_index), 7)))
        rows = np.arange(1)
        scheds = {}
        for role, pol in (("assistant", self.assistant), ("crash_predictor", self.crash_predictor)):
            if pol is not None:
                pol.reset(1, [gens[role]])
                scheds[role] = Schedule(pol, dt)
        pad = max([s.span for s in scheds.values()] + [self.human.span(dt)])
        hist = History(N, pad, theta0)
        self.human.start(N, gens, hist, dt)

        log = TrialLog.empty(1, N, dt_s=dt, first_trial=spec.trial_index)
        log.reset[0, 0] = True
        arrow_log = np.zeros(N, dtype=np.int8)
        catch_log = np.zeros(N, dtype=bool)
        dis_windows, dis_model, dis_human, dis_step = [], [], [], []

        if start_prompt:
            self.wait_for_space(start_prompt)
        if self.display is not None:
            self.display.start_trial(theta0, np.random.default_rng(cue_rng.integers(2 ** 63)))

        # One trial at a time: numpy scalars through the engine's own functions (arrays of one
        # element cost several times more per 5-ms step).
        theta, omega = np.float64(theta0), np.float64(0.0)
        assist_out, prob, alarm = 0.0, float("nan"), np.False_
        safe, danger = math.radians(self.gate.safe_deg), math.radians(self.gate.danger_deg)
        has_cp = self.crash_predictor is not None
        sched_a = scheds.get("assistant")
        sched_c = scheds.get("crash_predictor")
        gate = self.gate
        scale = float(spec.time_scale)
        n = 0
        frames = 0
        paused = 0.0
        slip = 0.0
        max_lag = 0.0
        max_steps_frame = 0
        n_crashes = 0
        t_start = self.clock.now()
        catch_now, catch_dir = False, 0
        while n < N:
            self.human.handle(self._pump())
            if spec.catch and spec.mode == "assisted":
                catch_now = bool(cue_rng.uniform() < spec.catch_prob)
                catch_dir = 1 if cue_rng.uniform() < 0.5 else -1
            ideal = (self.clock.now() - t_start - paused - slip) * scale / dt
            target = min(N, int(math.floor(ideal + 1e-9)))
            if target - n > spec.max_steps_per_frame:  # the lock slips rather than freeze the screen
                slip += (target - n - spec.max_steps_per_frame) * dt / scale
                target = n + spec.max_steps_per_frame
            max_steps_frame = max(max_steps_frame, target - n)
            crashed_this_frame = False
            while n < target:
                if has_cp and sched_c.due(n):
                    if safe < abs(theta) <= danger:
                        prob = float(np.asarray(self.crash_predictor.act(hist.window(sched_c, n), rows))[0])
                    else:
                        prob = float("nan")
                    alarm = np.bool_(prob > gate.threshold)
                new_model = sched_a is not None and sched_a.due(n)
                if new_model:
                    a = float(np.asarray(self.assistant.act(hist.window(sched_a, n), rows), float)[0])
                    assist_out = min(max(a, -1.0), 1.0)
                trig = bool(triggered(theta, alarm if has_cp else None, gate))
                cue = 0
                if spec.mode == "assisted":
                    cue = catch_dir if catch_now else (_sign(assist_out) if trig else 0)
                h = float(self.human.deflection(n, cue))
                if spec.mode == "coaching":
                    dis = h != 0.0 and _sign(h) != _sign(assist_out)
                    d = -assist_out if dis and spec.coaching_execute == "human_direction" else assist_out
                    pilot_a, assist_a, actor, trig_flag = assist_out, h, ACTOR_PILOT, dis
                    if dis and new_model:
                        dis_windows.append(hist.window(sched_a, n)[0].copy())
                        dis_model.append(assist_out)
                        dis_human.append(h)
                        dis_step.append(n)
                else:
                    d = min(max(h, -1.0), 1.0)
                    pilot_a = h
                    assist_a = assist_out if sched_a is not None else float("nan")
                    actor = ACTOR_HUMAN_CUED if cue != 0 else ACTOR_PILOT
                    trig_flag = trig
                arrow_log[n], catch_log[n] = cue, catch_now and spec.mode == "assisted"
                d = np.float64(d)
                destab = bool(physics.is_destabilizing(theta, omega, d))
                log.record(n, theta, omega, d, actor, pilot_a, assist_a, destab, prob, trig_flag)
                theta, omega, crashed = physics.step(p, theta, omega, d)
                hist.append(n, float(theta), float(omega), float(d), destab)
                if crashed:
                    log.crash[0, n] = True
                    theta = np.float64(reset_pool[n_crashes % n_pool])
                    omega = np.float64(0.0)
                    n_crashes += 1
                    hist.reset(n, float(theta))
                    if n + 1 < N:
                        log.reset[0, n + 1] = True
                    alarm, prob = np.False_, float("nan")
                    self.human.on_crash()
                    for pol in (self.assistant, self.crash_predictor):
                        if pol is not None:
                            pol.on_crash(rows)
                    if self.display is not None:
                        self.display.on_reset(float(theta))
                    crashed_this_frame = True
                n += 1
                if crashed_this_frame and spec.pause_on_crash and spec.prompts:
                    break
            lag = (self.clock.now() - t_start - paused - slip) * scale / dt - n
            if n < N:
                max_lag = max(max_lag, lag)
            if self.display is not None:
                self.display.frame(float(theta), int(arrow_log[n - 1]) if n else 0, (N - n) * dt,
                                   {"theta_deg": f"{math.degrees(theta):.1f}", "d": f"{log.d[0, n - 1]:.2f}"}
                                   if n else None)
            frames += 1
            if crashed_this_frame and spec.pause_on_crash and spec.prompts and n < N:
                paused += self.wait_for_space(["You have crashed.", "Press space to continue"])
            next_t = t_start + paused + slip + frames / spec.fps
            self.clock.sleep(next_t - self.clock.now())
        wall = self.clock.now() - t_start - paused
        cues = pd.DataFrame({"step": np.arange(N), "arrow": arrow_log, "catch": catch_log})
        W = scheds["assistant"].offsets.size if "assistant" in scheds else 1
        disagreements = {
            "window": np.asarray(dis_windows, float).reshape(-1, W, 4),
            "model_action": np.asarray(dis_model, float),
            "human_action": np.asarray(dis_human, float),
            "step": np.asarray(dis_step, np.int64),
        }
        meta = {
            **asdict(spec), "n_steps": N, "dt_s": dt, "frames": frames, "physics_s": N * dt,
            "wall_s": wall, "paused_s": paused, "slip_s": slip, "max_steps_per_frame_used": max_steps_frame,
            "max_lag_steps": max_lag, "crashes": n_crashes, "disagreements": int(len(dis_model)),
            "assistant": getattr(self.assistant, "name", None),
            "crash_predictor": getattr(self.crash_predictor, "name", None),
            "clock": type(self.clock).__name__,
        }
        return TrialResult(log, cues, disagreements, meta)
