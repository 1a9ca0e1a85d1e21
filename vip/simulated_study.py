"""A two-session human–AI study without people, as a library (`vip.hitl_sim` is its command line).

For each simulated participant a synthetic person (`study.simulation.people`, a pilot config such
as `vip.data.synthetic.human_pilot`) holds the joystick (`vip.play.input.PolicyInput`) through the
same code path a person uses: `vip.play.protocol.SessionRunner`, the real-time loop on a
simulated clock, the headless pygame display and the pygame event queue (prompts answered by
synthetic SPACE presses). Order: everyone's session 1 → `vip.finetuning` for every assistant that
session 2 flies → everyone's session 2 → a survey answered from the person's own results (impact
and trust rise with the crash reduction the arrows brought) → `vip.study_report.human_ai_report`.
"""
from __future__ import annotations

import os
import shutil
import time
from pathlib import Path
from typing import Callable, Mapping

# before pygame is imported (by vip.play): no window, no sound card, no greeting banner
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import pygame  # noqa: E402

from vip.config import ConfigError, build_policy  # noqa: E402
from vip.finetuning.assistant import finetune  # noqa: E402
from vip.finetuning.config import check as check_finetune  # noqa: E402
from vip.models.threads import one_torch_thread  # noqa: E402
from vip.play import store  # noqa: E402
from vip.play.app import merged_display  # noqa: E402
from vip.play.clock import FakeClock  # noqa: E402
from vip.play.display import Display, DisplayParams  # noqa: E402
from vip.play.events import ScriptedEvents  # noqa: E402
from vip.play.input import PolicyInput  # noqa: E402
from vip.play.protocol import Devices, SessionRunner, assistant_key  # noqa: E402
from vip.play.realtime import TrialSpec, rule_from  # noqa: E402
from vip.play.survey import assisted_tasks, run_survey, scripted  # noqa: E402
from vip.play.tracking import task_logger  # noqa: E402
from vip.study_report import human_ai_report  # noqa: E402


def finetune_config(cfg: Mapping, key: str) -> dict:
    """The config `vip.finetuning.assistant.finetune` takes for assistant `key`: the `finetune`
    section with the study, its physics and store, and the study's folder as the coaching data."""
    return {**cfg["finetune"], "study": cfg["study"], "physics": cfg["physics"], "tracking": cfg["tracking"],
            "data_dir": str(cfg["study"]["out_dir"]), "assistant_key": key}


def study_plan(cfg: Mapping) -> tuple[list[str], list[str]]:
    """(participants, the assistants to fine-tune between the sessions). Raises ConfigError (one
    line) before anything runs for a bad `execute` or `follow` setting, an assistant of session 2
    that nobody coaches in session 1, or one that cannot be fine-tuned."""
    study = cfg["study"]
    try:
        TrialSpec(**rule_from(cfg))
    except ValueError as e:
        raise ConfigError(str(e)) from None
    participants = list(study["assignment"])[: int(study["simulation"]["participants"])]
    coached = {assistant_key(study, p, 1) for p in participants}
    needed = sorted({assistant_key(study, p, 2) for p in participants})
    for key in needed:
        if key not in coached:
            raise ConfigError(f"assistant {key} is used in session 2 but nobody coached it in session 1")
        check_finetune(finetune_config(cfg, key))
    return participants, needed


def synthetic_devices(cfg: Mapping, participant_index: int, display: Display | None) -> Devices:
    """The devices of one simulated participant: their synthetic person on the joystick, a
    simulated clock (frames late by up to `clock_overshoot_s`), prompts answered by SPACE presses."""
    sim = cfg["study"]["simulation"]
    people = sim["people"]
    pilot = build_policy(people[participant_index % len(people)], "study.simulation.people")
    inp = cfg["input"]
    human = PolicyInput(pilot, cue_deflection=float(inp["cue_deflection"]), dead_zone=float(inp["dead_zone"]))
    clock = FakeClock(overshoot_s=float(sim["clock_overshoot_s"]), seed=participant_index)
    events = ScriptedEvents(None, prompt_delay_s=float(sim["prompt_delay_s"]))
    return Devices(human=human, clock=clock, events=events, display=display)


def survey_answers(out_dir: Path, study: Mapping, participant: str) -> list[str]:
    """A simulated person's answers: impact/trust from the crash change the arrows brought."""
    def crashes(session, task):
        _, metas = store.load_task(store.task_dir(out_dir, participant, session, task))
        return sum(m["crashes"] for m in metas)

    answers, gains = [], []
    for s, name, _, _ in assisted_tasks(study):
        solo = crashes(s, "solo")
        gain = (solo - crashes(s, name)) / max(solo, 1)
        gains.append(gain)
        impact = int(min(5, max(1, round(3 + 4 * gain))))
        answers += [str(impact), str(int(min(5, max(1, impact + (1 if gain > 0.25 else 0)))))]
    answers.append("3")
    answers.append(str(1 + max(range(len(gains)), key=lambda i: gains[i])))
    return answers


def simulate_study(cfg: Mapping, say: Callable[[str], None] = print) -> dict:
    """Both sessions of every simulated participant, the fine-tuning between them, the surveys
    and the study report, for the composed conf/hitl_sim.yaml; writes <study.out_dir>/hitl_sim.json."""
    participants, needed = study_plan(cfg)
    one_torch_thread()
    t0 = time.perf_counter()
    study, sim = cfg["study"], cfg["study"]["simulation"]
    out_dir = Path(study["out_dir"])
    if sim["fresh"] and out_dir.exists():
        shutil.rmtree(out_dir)
    display = None
    if sim["render"]:
        pygame.init()
        display = Display(DisplayParams(**merged_display(cfg)))
    on_task_done = task_logger(cfg) if cfg["mlflow"] else None
    timings = {}

    def run_session(session: int) -> None:
        t = time.perf_counter()
        for i, p in enumerate(participants):
            SessionRunner(cfg, p, session, synthetic_devices(cfg, i, display), on_task_done=on_task_done,
                          say=lambda _m: None).run()
            say(f"[vip.hitl_sim] {p} session {session} done ({time.perf_counter() - t:.1f} s)")
        timings[f"session{session}_s"] = time.perf_counter() - t

    run_session(1)
    t = time.perf_counter()
    finetuned = {key: finetune(finetune_config(cfg, key)) for key in needed}
    timings["finetune_s"] = time.perf_counter() - t
    run_session(2)
    for p in participants:
        run_survey(study, p, out_dir, ask=scripted(survey_answers(out_dir, study, p)), say=lambda _m: None)
    t = time.perf_counter()
    report = human_ai_report(out_dir, out_dir / "report")
    timings["report_s"] = time.perf_counter() - t
    timings["total_s"] = time.perf_counter() - t0
    store.write_json(out_dir / "hitl_sim.json", {"participants": participants, "timings": timings,
                                                 "finetuned": finetuned})
    say(f"[vip.hitl_sim] {len(participants)} participants, both sessions, fine-tuning and report in "
        f"{timings['total_s']:.1f} s -> {out_dir}")
    return {"participants": participants, "timings": timings, "finetuned": finetuned, "report": report,
            "out_dir": str(out_dir)}
