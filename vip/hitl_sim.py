"""The whole two-session study without people (`python -m vip.hitl_sim`, `make hitl-sim`).

    python -m vip.hitl_sim [study=hitl_sim] [study.simulation.participants=4] [study.trial_duration_s=30]
                           [finetune.evaluate.n_trials=5 ...]   (overrides of conf/finetune.yaml)

For each simulated participant a synthetic person (`study.simulation.people`, a pilot config such
as `vip.data.synthetic.human_pilot`) holds the joystick (`vip.play.input.PolicyInput`) through the
same code path a person uses: `vip.play.protocol.SessionRunner`, the real-time loop on a
simulated clock, the headless pygame display and the pygame event queue (prompts answered by
synthetic SPACE presses). Order: everyone's session 1 → `vip.finetune` for every assistant that
was coached → everyone's session 2 → a survey answered from the person's own results (impact and
trust rise with the crash reduction the arrows brought) → `vip.study_report.human_ai_report`.
"""
from __future__ import annotations

import os
import shutil
import sys
import time
from pathlib import Path
from typing import Mapping

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

CONF_DIR = str(Path(__file__).resolve().parent.parent / "conf")


def compose(config_name: str, overrides: list[str]) -> dict:
    from hydra import compose as _compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from vip.config import to_container

    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
            return to_container(_compose(config_name=config_name, overrides=overrides))
    finally:
        GlobalHydra.instance().clear()


def split_study(overrides: list[str]) -> tuple[str, list[str]]:
    study, rest = "hitl_sim", []
    for o in overrides:
        if o.startswith(("study=", "+study=")):
            study = o.split("=", 1)[1]
        else:
            rest.append(o)
    return study, rest


def _devices(cfg: Mapping, participant_index: int, display):
    from vip.config import build_policy
    from vip.play.clock import FakeClock
    from vip.play.events import ScriptedEvents
    from vip.play.input import PolicyInput
    from vip.play.protocol import Devices

    sim = cfg["study"]["simulation"]
    people = sim["people"]
    pilot = build_policy(people[participant_index % len(people)], "study.simulation.people")
    inp = cfg["input"]
    human = PolicyInput(pilot, **{k: float(inp[k]) for k in ("cue_deflection", "dead_zone") if k in inp})
    clock = FakeClock(overshoot_s=float(sim.get("clock_overshoot_s", 0.0)), seed=participant_index)
    return Devices(human=human, clock=clock, events=ScriptedEvents(None, prompt_delay_s=0.3), display=display)


def survey_answers(out_dir: Path, study: Mapping, participant: str) -> list[str]:
    """A simulated person's answers: impact/trust from the crash change the arrows brought."""
    from vip.play import store
    from vip.play.survey import assisted_tasks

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


def simulate_study(overrides: list[str] | None = None, say=print) -> dict:
    import torch

    from vip.finetune import finetune
    from vip.play import store
    from vip.play.protocol import SessionRunner, assistant_key
    from vip.play.realtime import TrialSpec, rule_from
    from vip.play.survey import run_survey, scripted
    from vip.study_report import human_ai_report

    torch.set_num_threads(1)
    study_name, rest = split_study(list(overrides or []))
    ft_rest = [o[len("finetune."):] for o in rest if o.startswith("finetune.")]
    rest = [o for o in rest if not o.startswith("finetune.")]
    t0 = time.perf_counter()
    cfg = compose("play", [f"+study={study_name}", "clock=fake", "prompts=true", "pause_on_crash=false",
                           "headless=true"] + rest)
    study, sim = cfg["study"], cfg["study"]["simulation"]
    TrialSpec(**rule_from(cfg))  # a bad `execute` or `follow` setting fails before anything runs
    cfg["fps"] = float(sim.get("fps", cfg["fps"]))
    out_dir = Path(study["out_dir"])
    if sim.get("fresh", True) and out_dir.exists():
        shutil.rmtree(out_dir)
    participants = list(study["assignment"])[: int(sim["participants"])]
    display = None
    if sim.get("render", True):
        import pygame

        from vip.play.app import merged_display
        from vip.play.display import Display, DisplayParams

        pygame.init()
        display = Display(DisplayParams(**merged_display(cfg)))
    timings = {}
    on_task_done = None
    if cfg.get("mlflow"):
        from vip.play.tracking import task_logger

        on_task_done = task_logger(cfg)

    def run_session(session: int) -> None:
        t = time.perf_counter()
        for i, p in enumerate(participants):
            SessionRunner(cfg, p, session, _devices(cfg, i, display), on_task_done=on_task_done,
                          say=lambda _m: None).run()
            say(f"[vip.hitl_sim] {p} session {session} done ({time.perf_counter() - t:.1f} s)")
        timings[f"session{session}_s"] = time.perf_counter() - t

    run_session(1)
    t = time.perf_counter()
    coached = sorted({assistant_key(study, p, 1) for p in participants})
    needed = sorted({assistant_key(study, p, 2) for p in participants})
    finetuned = {}
    ft_overrides = [f"study={study_name}", f"data_dir={out_dir}"] + [
        o for o in rest if o.startswith(("tracking.", "physics", "study."))] + ft_rest
    for key in needed:
        if key not in coached:
            raise ValueError(f"assistant {key} is used in session 2 but nobody coached it in session 1")
        finetuned[key] = finetune(compose("finetune", ft_overrides + [f"assistant_key={key}"]))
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


def main(argv: list[str] | None = None) -> None:
    from vip.cli import HELP_FLAGS, app_help
    from vip.config import ConfigError
    from vip.registry import ModelNotRegistered

    argv = sys.argv[1:] if argv is None else argv
    if any(a in HELP_FLAGS for a in argv):
        print(app_help(__doc__, CONF_DIR, "play", help_name="hitl_sim"))
        return
    try:
        simulate_study(argv)
    except (ConfigError, ValueError, ModelNotRegistered) as e:
        print(f"vip.hitl_sim: error: {e}", file=sys.stderr)
        raise SystemExit(2)


if __name__ == "__main__":
    main()
