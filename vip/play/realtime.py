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

Within a frame, per step n, the co-performance kernel's order (`vip.sim.coperf`, the engine's):
1. `sense`: the assistant at its own rate (evaluated at every update: its cue and, in coaching,
   its flying need it everywhere) and the crash predictor (if any) at its own, gated as in the
   engine (only where it can change the decision, 12° < |θ| ≤ 15°); outputs held between updates;
   triggered = the engine's rule (`vip.sim.trigger.triggered`);
2. the cue: in `assisted` trials the arrow sign(assistant output) while triggered; in a catch
   trial, each frame with probability `catch_prob` a random arrow instead, regardless of the
   trigger (REF `--catch_trial`);
3. the executed d, by the trial's executed-action rule `execute`:
   `human` — the person's deflection for step n (`vip.play.input`, held over the frame for a
   device) executes unchanged (actor 4 while a cue is shown, else 1: REF's human-pilot rule);
   `lagged` | `onset` | `ref` — a simulated pilot (`PolicyInput`) flies as the engine's pilots do:
   the kernel evaluates its policy, and the engine's follow rule with the trial's `follow`
   settings executes the assistant's suggestions (not the arrows: a catch trial's random arrows
   change nothing), so a trial is, step for step, the engine's trial of the same seed and index
   (`tests/test_kernel_equivalence.py`). A `solo` trial has no assistant: the pilot's own action.
   `coaching` — the assistant flies (actor 1) and the person (or simulated pilot) pushes toward
   the direction they think right: where that input is non-zero and its sign differs from the
   model's, the step is a *disagreement* (logged as `triggered`), d is the model's magnitude in
   the person's direction (REF HITL mode; `coaching_execute: model` keeps the model's action), and
   at each model update in disagreement the model's input window and both actions are stored for
   fine-tuning;
4. `advance`: log, one physics step, history; on a crash the state is reset (engine streams, the
   engine's reset rule) and, if asked, the person is prompted to press space.

Logged: the engine's per-step schema (`vip.sim.log.TrialLog`; pilot_action = the person's input,
or the model's action in coaching; assistant_action = the assistant's output, or the person's
input in coaching), plus per-step cues (arrow shown, catch flag).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import Mapping

import numpy as np
import pandas as pd

from vip.config import FOLLOW_SETTINGS, follow_params
from vip.play.events import is_quit, is_space
from vip.sim import physics
from vip.sim.coperf import CoPerformance, CrashGate, TrialParams
from vip.sim.trigger import ACTOR_PILOT, GateParams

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


def rule_from(cfg: Mapping) -> dict:
    """`execute` and `follow` of a play config as TrialSpec fields (absent: TrialSpec's defaults)."""
    return {k: cfg[k] for k in ("execute", "follow") if cfg.get(k) is not None}


def pace_from(cfg: Mapping) -> dict:
    """A play config's frame pacing, crash pause, prompts and rule as TrialSpec fields (each default
    is stated once, in conf/play.yaml); free play and a study session build their trials from it."""
    return {"fps": float(cfg["fps"]), "pause_on_crash": bool(cfg["pause_on_crash"]), "prompts": bool(cfg["prompts"]),
            "max_steps_per_frame": int(cfg["max_steps_per_frame"]), "time_scale": check_time_scale(cfg["time_scale"]),
            **rule_from(cfg)}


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
    execute: str = "human"  # human | lagged | onset | ref (a simulated pilot by the engine's rule)
    follow: Mapping = field(default_factory=dict)  # follow settings; absent: conf/trial/default.yaml's

    def __post_init__(self):
        check_time_scale(self.time_scale)
        if self.mode not in MODES:
            raise ValueError(f"mode={self.mode!r} is invalid: expected one of {', '.join(MODES)}")
        if self.coaching_execute not in ("human_direction", "model"):
            raise ValueError(f"coaching_execute={self.coaching_execute!r} is invalid: "
                             "expected 'human_direction' or 'model'")
        self.params()  # a bad rule or follow setting fails here, in one line

    def params(self) -> TrialParams:
        """This trial as the engine's trial `trial_index` of `seed`: one row, the follow rule and
        settings, the assistant evaluated at every update (see the module docstring)."""
        return replace(follow_params(self.execute, self.follow), n_trials=1, duration_s=float(self.duration_s),
                       seed=int(self.seed), first_trial=int(self.trial_index), assistant_evaluate="always")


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
        self.pilot = None  # the simulated pilot the kernel flies (execute ≠ human)
        if spec.execute != "human":
            self.pilot = getattr(human, "policy", None)
            if self.pilot is None:
                raise ValueError(f"execute={spec.execute!r} needs a simulated pilot (input.device=policy), "
                                 f"not {type(human).__name__}")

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
        simulated = self.pilot is not None
        gate = CrashGate(self.crash_predictor, self.gate) if self.crash_predictor is not None else None
        k = CoPerformance(p, spec.params(), [self.pilot], [None if spec.mode == "solo" else self.assistant], gate,
                          reach=1 if simulated else self.human.span(dt))
        N = k.n_steps
        if not simulated:
            self.human.start(k)
        cue_rng = np.random.default_rng(np.random.SeedSequence(entropy=int(spec.seed),
                                                               spawn_key=(int(spec.trial_index), 7)))
        sched_a = k.helpers[0].schedule if k.helpers else None
        arrow_log = np.zeros(N, dtype=np.int8)
        catch_log = np.zeros(N, dtype=bool)
        dis_windows, dis_model, dis_human, dis_step = [], [], [], []

        if start_prompt:
            self.wait_for_space(start_prompt)
        if self.display is not None:
            self.display.start_trial(float(k.theta[0]), np.random.default_rng(cue_rng.integers(2 ** 63)))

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
                trig = k.sense(n)
                a = float(k.assist_out[0])  # NaN without an assistant
                cue = 0
                if spec.mode == "assisted":
                    cue = catch_dir if catch_now else (_sign(a) if trig[0] else 0)
                h = float(k.pilot_out[0]) if simulated else float(self.human.deflection(n, cue))
                if spec.mode == "coaching":
                    dis = h != 0.0 and _sign(h) != _sign(a)
                    d = -a if dis and spec.coaching_execute == "human_direction" else a
                    if dis and sched_a.due(n):
                        dis_windows.append(k.window(sched_a, n)[0].copy())
                        dis_model.append(a)
                        dis_human.append(h)
                        dis_step.append(n)
                    crashed = k.advance(n, d, ACTOR_PILOT, dis, pilot=a, assistant=h)
                elif simulated:
                    d, actor = k.follow(n, trig)
                    crashed = k.advance(n, d, actor, trig)
                else:
                    k.pilot_out[0] = h
                    crashed = k.advance(n, min(max(h, -1.0), 1.0), ACTOR_HUMAN_CUED if cue != 0 else ACTOR_PILOT, trig)
                arrow_log[n], catch_log[n] = cue, catch_now and spec.mode == "assisted"
                if crashed[0]:
                    n_crashes += 1
                    if not simulated:
                        self.human.on_crash()
                    if self.display is not None:
                        self.display.on_reset(float(k.theta[0]))
                    crashed_this_frame = True
                n += 1
                if crashed_this_frame and spec.pause_on_crash and spec.prompts:
                    break
            lag = (self.clock.now() - t_start - paused - slip) * scale / dt - n
            if n < N:
                max_lag = max(max_lag, lag)
            if self.display is not None:
                theta = float(k.theta[0])
                self.display.frame(theta, int(arrow_log[n - 1]) if n else 0, (N - n) * dt,
                                   {"theta_deg": f"{math.degrees(theta):.1f}", "d": f"{k.log.d[0, n - 1]:.2f}"}
                                   if n else None)
            frames += 1
            if crashed_this_frame and spec.pause_on_crash and spec.prompts and n < N:
                paused += self.wait_for_space(["You have crashed.", "Press space to continue"])
            next_t = t_start + paused + slip + frames / spec.fps
            self.clock.sleep(next_t - self.clock.now())
        wall = self.clock.now() - t_start - paused
        cues = pd.DataFrame({"step": np.arange(N), "arrow": arrow_log, "catch": catch_log})
        W = sched_a.offsets.size if sched_a is not None else 1
        disagreements = {
            "window": np.asarray(dis_windows, float).reshape(-1, W, 4),
            "model_action": np.asarray(dis_model, float),
            "human_action": np.asarray(dis_human, float),
            "step": np.asarray(dis_step, np.int64),
        }
        meta = {
            **asdict(spec), "follow": {f: getattr(k.trial, f) for f in FOLLOW_SETTINGS}, "n_steps": N, "dt_s": dt, "frames": frames, "physics_s": N * dt,
            "wall_s": wall, "paused_s": paused, "slip_s": slip, "max_steps_per_frame_used": max_steps_frame,
            "max_lag_steps": max_lag, "crashes": n_crashes, "disagreements": int(len(dis_model)),
            "assistant": getattr(self.assistant, "name", None),
            "crash_predictor": getattr(self.crash_predictor, "name", None),
            "clock": type(self.clock).__name__,
        }
        return TrialResult(k.log, cues, disagreements, meta)
