"""`python -m vip.play`: build the devices from the config and run free play or a study session.

Kept apart from `__main__` so tests and the simulated study call the same function with a
composed config and their own devices (a simulated clock, scripted events, a synthetic person).
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Callable, Mapping

from vip.config import build_policy, physics_params
from vip.play import store
from vip.play.clock import make_clock
from vip.play.display import Display, DisplayParams
from vip.play.events import PygameEvents
from vip.play.input import DeviceInput, PolicyInput
from vip.play.protocol import Devices, SessionRunner, build_crash_gate, use_store
from vip.play.realtime import RealtimeTrial, TrialSpec, check_time_scale, pace_from, rule_from
from vip.play.survey import run_survey
from vip.play.tracking import task_logger


def merged_display(cfg: Mapping) -> dict:
    d = dict(cfg.get("display") or {})
    d.update((cfg.get("study") or {}).get("display") or {})
    return d


def make_devices(cfg: Mapping, human=None, clock=None, events=None, display=None) -> Devices:
    """Devices from the config; any of them can be given instead (tests, simulations)."""
    if cfg.get("headless"):
        os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    # the VIP makes no sound: without this SDL opens the sound card at pygame.init() and ALSA
    # prints eight lines of errors on a machine without one; also pygame's greeting banner
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    import pygame

    pygame.init()
    if human is None:
        inp = cfg["input"]
        device = inp["device"]
        if device == "policy":
            pilot = build_policy(inp.get("pilot"), "input.pilot")
            if pilot is None:
                raise ValueError("input.device=policy needs input.pilot (a pilot config)")
            human = PolicyInput(pilot, **{k: float(inp[k]) for k in ("cue_deflection", "dead_zone") if k in inp})
        elif device in ("joystick", "keyboard"):
            human = DeviceInput(axis=int(inp["axis"]), dead_zone=float(inp["dead_zone"]),
                                use_joystick=device == "joystick")
        else:
            raise ValueError(f"input.device={device!r} is invalid: expected joystick, keyboard or policy")
    if clock is None:
        clock = make_clock(str(cfg["clock"]))
    if events is None:
        events = PygameEvents()
    if display is None:
        display = Display(DisplayParams(**merged_display(cfg)))
    return Devices(human=human, clock=clock, events=events, display=display)


def free_play(cfg: Mapping, dev: Devices, say: Callable[[str], None] = print) -> list[Path]:
    """`n_trials` trials of `mode` with `assistant` (no study), saved like study trials."""
    use_store(cfg)
    assistant = build_policy(cfg.get("assistant"), "assistant")
    predictor, gate = build_crash_gate(cfg.get("crash_predictor"))
    folder = Path(cfg["out_dir"]) / str(cfg["participant"]) / "play" / cfg["mode"]
    paths = []
    start = len(list(folder.glob("trial_*.json"))) if folder.exists() else 0
    for i in range(start, start + int(cfg["n_trials"])):
        spec = TrialSpec(mode=cfg["mode"], duration_s=float(cfg["duration_s"]), seed=int(cfg["seed"]),
                         trial_index=i, catch=bool(cfg["catch"]), catch_prob=float(cfg["catch_prob"]),
                         coaching_execute=str(cfg["coaching_execute"]), **pace_from(cfg))
        trial = RealtimeTrial(physics_params(cfg["physics"]), spec, dev.human, dev.clock, dev.events,
                              display=dev.display, assistant=assistant, crash_predictor=predictor, gate=gate)
        result = trial.run(start_prompt=[f"{cfg['mode']} trial {i + 1}", "Press space to start."])
        paths.append(store.save_trial(folder, i, result, {"participant": cfg.get("participant"), "task": cfg["mode"]}))
        say(f"[vip.play] {cfg['mode']} trial {i}: {result.meta['crashes']} crashes -> {paths[-1]}")
    return paths


def play(cfg: Mapping, devices: Devices | None = None, ask: Callable[[str], str] = input,
         say: Callable[[str], None] = print):
    """Free play, or one session of `cfg.study` (+ the survey after session 2)."""
    check_time_scale(cfg["time_scale"])  # before a window opens
    TrialSpec(**rule_from(cfg))  # so does a bad `execute` or `follow` setting
    dev = devices or make_devices(cfg)
    if not cfg.get("study"):
        return free_play(cfg, dev, say)
    on_task_done = None
    if cfg.get("mlflow"):
        on_task_done = task_logger(cfg)
    runner = SessionRunner(cfg, str(cfg["participant"]), int(cfg["session"]), dev, on_task_done, say)
    state = runner.run()
    if int(cfg["session"]) == 2 and cfg["survey"]:
        survey_path = runner.out_dir / str(cfg["participant"]) / "survey.json"
        if not survey_path.exists():
            run_survey(cfg["study"], str(cfg["participant"]), runner.out_dir, ask=ask, say=say)
    return state
