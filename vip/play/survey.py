"""The survey after session 2 (paper §5.2, after Muir & Moray 1994), in the terminal.

Per assisted task the participant met (they are named by session and task, never by model, since
participants were not told which model assisted them): perceived impact on their performance and
trust, each on a 5-point scale; then their own solo performance and which assisted task's
assistant they preferred. Answers are stored with the participant's runs as `survey.json`
together with which assistant (key, label, version) each question was about.

`ask` is injected (default: `input`), so tests and simulated sessions answer without a terminal.
An invalid answer is asked again, at most `max_attempts` times.
"""
from __future__ import annotations

import datetime as _dt
from pathlib import Path
from typing import Callable, Mapping

from vip.play import store
from vip.play.protocol import assistant_key

IMPACT = "How did the arrows change your performance? 1 much worse, 2 worse, 3 no change, 4 better, 5 much better"
TRUST = "How much did you trust the arrows? 1 not at all, 2 little, 3 somewhat, 4 much, 5 completely"
SOLO = "How well did you balance on your own? 1 very badly, 2 badly, 3 fair, 4 well, 5 very well"
SCALE = (1, 2, 3, 4, 5)


def assisted_tasks(study: Mapping) -> list[tuple[int, str, int, str | None]]:
    """(session, task name, which assistant, version) of every assisted task of the protocol."""
    out = []
    for s, tasks in enumerate(study["sessions"], start=1):
        for t in tasks:
            if t["mode"] == "assisted":
                out.append((s, t["task"], int(t["assistant"]), t.get("version")))
    return out


def _ask_choice(ask: Callable[[str], str], question: str, choices: tuple, max_attempts: int):
    for _ in range(max_attempts):
        answer = str(ask(f"{question}\n> ")).strip()
        if answer.isdigit() and int(answer) in choices:
            return int(answer)
    raise ValueError(f"no valid answer to {question!r} after {max_attempts} attempts (expected {choices})")


def run_survey(study: Mapping, participant: str, out_dir, ask: Callable[[str], str] = input,
               say: Callable[[str], None] = print, max_attempts: int = 5) -> dict:
    tasks = assisted_tasks(study)
    say(f"Survey for {participant}: {len(tasks)} assisted tasks. Answer with a number.")
    answers = {"participant": participant, "study": study.get("name"), "tasks": []}
    for s, name, which, version in tasks:
        key = assistant_key(study, participant, which)
        say(f"-- Session {s}, task '{name}' --")
        answers["tasks"].append({
            "session": s, "task": name, "assistant_key": key,
            "assistant_label": study["assistants"][key].get("label", key),
            "assistant_version": version or "original",
            "impact": _ask_choice(ask, IMPACT, SCALE, max_attempts),
            "trust": _ask_choice(ask, TRUST, SCALE, max_attempts),
        })
    answers["solo_self_rating"] = _ask_choice(ask, SOLO, SCALE, max_attempts)
    listing = "; ".join(f"{i + 1} session {t['session']} {t['task']}" for i, t in enumerate(answers["tasks"]))
    pref = _ask_choice(ask, f"Which task's arrows did you prefer? {listing}",
                       tuple(range(1, len(tasks) + 1)), max_attempts)
    answers["preferred"] = answers["tasks"][pref - 1] | {"choice": pref}
    answers["answered_at"] = _dt.datetime.now().isoformat(timespec="seconds")
    path = Path(out_dir) / participant / "survey.json"
    store.write_json(path, answers)
    say(f"[vip.play] survey saved to {path}")
    return answers


def scripted(answers) -> Callable[[str], str]:
    """An `ask` that returns the given answers in order (tests, simulated sessions)."""
    it = iter(answers)
    return lambda _question: next(it)
