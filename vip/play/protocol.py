"""The two-session human-subject protocol (paper §5.2), one participant and session per call.

    python -m vip.play +study=human_ai session=1 participant=P01
    python -m vip.play +study=human_ai session=2 participant=P01      # then the survey

Session 1: `solo` (3 × 30 s), `assisted` (the participant's session-1 assistant offers arrow cues),
`coaching` (that assistant flies; the participant pushes toward the direction they think right;
disagreements are stored for fine-tuning). Session 2: `solo`, `assisted_original` (a different
assistant), `assisted_finetuned` (that assistant's `hitl` version, fine-tuned by `vip.finetune` on
the session-1 coaching data of everyone who coached it). The task list, the participant →
assistant assignment and the assistants are the study config (`conf/study/*.yaml`).

Why every assistant of a session is built before its first trial: a missing model (e.g. the
fine-tuned version not registered yet) must fail at once with the command that makes it, not in
the middle of a session with a participant waiting.

Trial seeds: trial i of every task of a participant's session uses the streams of
(seed of (study seed, participant index, session), trial i) — initial and reset angles are the same
in the solo and assisted trials it is compared with (common random numbers, as in the engine).
Catch trials (option): one seeded-random trial of each assisted task shows random arrows.
Resume: a trial is done when its metadata file exists (`vip.play.store`); rerunning the same
command continues at the first unfinished trial of the task it stopped in.
"""
from __future__ import annotations

import datetime as _dt
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping

import numpy as np

from vip.config import ConfigError, build_policy, crash_predictor_spec, physics_params
from vip.play import store
from vip.play.realtime import RealtimeTrial, SessionInterrupted, TrialSpec, check_time_scale, pace_from
from vip.sim.trigger import GateParams
from vip.study_models import finetuned_policy_config, original_policy_config

SESSIONS = (1, 2)


def _now() -> str:
    return _dt.datetime.now().isoformat(timespec="seconds")


# ---------------------------------------------------------------------------------------------
# The study config

# what a session reads from its study file, with no default in code (conf/study/human_ai.yaml)
STUDY_KEYS = ("seed", "trial_duration_s", "catch_trials", "catch_prob", "coaching_execute", "assistants")


@dataclass(frozen=True)
class Task:
    name: str
    mode: str
    assistant: int | None = None  # which of the participant's assistants: 1 (session 1) or 2
    version: str | None = None    # None: the original; "hitl": the fine-tuned version


def tasks_of(study: Mapping, session: int) -> list[Task]:
    sessions = study["sessions"]
    if session not in SESSIONS or session > len(sessions):
        raise ConfigError(f"session={session!r} is invalid: expected 1 or 2")
    return [Task(t["task"], t["mode"], t.get("assistant"), t.get("version")) for t in sessions[session - 1]]


def participant_index(study: Mapping, participant: str) -> int:
    names = list(study["assignment"])
    if participant not in names:
        raise ConfigError(f"participant={participant!r} is not in study.assignment: expected one of "
                          f"{', '.join(names)}")
    return names.index(participant)


def assistant_key(study: Mapping, participant: str, which: int) -> str:
    participant_index(study, participant)
    key = study["assignment"][participant][f"session{which}"]
    if key not in study["assistants"]:
        raise ConfigError(f"study.assignment.{participant}.session{which}={key!r} is not in study.assistants: "
                          f"expected one of {', '.join(study['assistants'])}")
    return key


def policy_config(study: Mapping, key: str, version: str | None = None) -> dict:
    """The assistant's policy config; for version 'hitl' its fine-tuned version's config."""
    entry = study["assistants"][key]
    if version is None:
        return original_policy_config(entry)

    command = (f"python -m vip.finetune study={study['name']} assistant={key} data={study['out_dir']} "
               "(after someone's session-1 coaching of it)")
    return finetuned_policy_config(entry, alias=version, command=command)


def session_seed(study: Mapping, participant: str, session: int) -> int:
    ss = np.random.SeedSequence(entropy=int(study["seed"]),
                                spawn_key=(participant_index(study, participant), int(session)))
    return int(ss.generate_state(1, dtype=np.uint32)[0])


def catch_trial_index(study: Mapping, participant: str, session: int, task_index: int) -> int | None:
    if not study["catch_trials"]:
        return None
    ss = np.random.SeedSequence(entropy=int(study["seed"]),
                                spawn_key=(participant_index(study, participant), int(session), int(task_index), 1))
    return int(np.random.default_rng(ss).integers(int(study["trials_per_task"])))


def build_crash_gate(section: Mapping | None):
    """(predictor or None, GateParams) from a crash_predictor config section."""
    if section is None:
        return None, GateParams()
    spec = crash_predictor_spec(section)
    if spec.target is None:
        return None, spec.gate
    return build_policy({"_target_": spec.target, **spec.kwargs}, "crash_predictor"), spec.gate


def use_store(cfg: Mapping) -> None:
    """Point MLflow at the configured store (registered assistants load from it)."""
    if cfg.get("tracking"):
        import mlflow

        from vip.tracking import absolute_uri  # lazy: mlflow (~2.5 s); vip.play --help imports this module

        mlflow.set_tracking_uri(absolute_uri(str(cfg["tracking"]["uri"])))


# ---------------------------------------------------------------------------------------------
# One session

@dataclass
class Devices:
    """What the session talks to: injected so tests and simulated sessions can run headless."""

    human: object                   # vip.play.input.DeviceInput | PolicyInput
    clock: object                   # vip.play.clock.RealClock | FakeClock
    events: object                  # vip.play.events.PygameEvents | ScriptedEvents
    display: object | None = None   # vip.play.display.Display


class SessionRunner:
    """Runs (or resumes) one participant's session of the study and writes its files."""

    def __init__(self, cfg: Mapping, participant: str, session: int, devices: Devices,
                 on_task_done: Callable[[dict], None] | None = None, say: Callable[[str], None] = print):
        self.cfg, self.study = cfg, cfg["study"]
        missing = [k for k in STUDY_KEYS if k not in self.study]
        if missing:
            raise ConfigError(f"study.{missing[0]} is missing: expected it in the study file "
                              "(conf/study/human_ai.yaml states each key)")
        self.participant, self.session = participant, int(session)
        self.dev = devices
        self.on_task_done = on_task_done
        self.say = say
        self.out_dir = Path(self.study.get("out_dir") or cfg["out_dir"])
        self.tasks = tasks_of(self.study, self.session)
        self.physics = physics_params(cfg["physics"])
        check_time_scale(cfg["time_scale"])  # a bad pace is one line before the first trial
        self.sdir = store.session_dir(self.out_dir, participant, self.session)

    def _assistants(self) -> dict[str, tuple[str, str | None, object]]:
        """task → (assistant key, version, policy); built up front (see module docstring)."""
        out = {}
        for t in self.tasks:
            if t.assistant is None:
                continue
            key = assistant_key(self.study, self.participant, t.assistant)
            pol = build_policy(policy_config(self.study, key, t.version), "assistant")
            out[t.name] = (key, t.version, pol)
        return out

    def _write_participant(self) -> None:
        path = self.out_dir / self.participant / "participant.json"
        info = store.read_json(path, {}) or {}
        info.update({"participant": self.participant, "study": self.study.get("name"),
                     "assignment": dict(self.study["assignment"][self.participant]),
                     "labels": {k: self.study["assistants"][k].get("label", k)
                                for k in dict(self.study["assignment"][self.participant]).values()}})
        store.write_json(path, info)

    def run(self) -> dict:
        study = self.study
        n_trials = int(study["trials_per_task"])
        seed = session_seed(study, self.participant, self.session)
        use_store(self.cfg)
        crash_predictor, gate = build_crash_gate(self.cfg.get("crash_predictor"))
        assistants = self._assistants()
        self._write_participant()
        state_path = self.sdir / "state.json"
        state = store.read_json(state_path) or {"participant": self.participant, "session": self.session,
                                                 "tasks": [t.name for t in self.tasks], "events": []}
        state["status"] = "running"
        state["events"].append({"at": _now(), "event": "start" if not state["events"] else "resume"})
        store.write_json(state_path, state)
        play = self.cfg
        for ti, task in enumerate(self.tasks):
            folder = store.task_dir(self.out_dir, self.participant, self.session, task.name)
            todo = [i for i in range(n_trials) if not store.trial_done(folder, i)]
            if not todo:
                continue
            state["current_task"] = task.name
            store.write_json(state_path, state)
            key, version, assistant = assistants.get(task.name, (None, None, None))
            catch_i = catch_trial_index(study, self.participant, self.session, ti) if task.mode == "assisted" else None
            for i in todo:
                spec = TrialSpec(mode=task.mode, duration_s=float(study["trial_duration_s"]), seed=seed,
                                 trial_index=i, catch=(i == catch_i), catch_prob=float(study["catch_prob"]),
                                 coaching_execute=str(study["coaching_execute"]), **pace_from(play))
                trial = RealtimeTrial(self.physics, spec, self.dev.human, self.dev.clock, self.dev.events,
                                      display=self.dev.display, assistant=assistant,
                                      crash_predictor=crash_predictor if task.mode == "assisted" else None,
                                      gate=gate)
                prompt = [f"Session {self.session}, task {ti + 1} of {len(self.tasks)}: {self._describe(task)}",
                          f"Trial {i + 1} of {n_trials}. Press space to start."]
                try:
                    t0 = time.perf_counter()
                    result = trial.run(start_prompt=prompt)
                except SessionInterrupted:
                    state["status"] = "interrupted"
                    state["events"].append({"at": _now(), "event": "interrupted", "task": task.name, "trial": i})
                    store.write_json(state_path, state)
                    self.say(f"[vip.play] interrupted in {task.name} trial {i}; rerun the same command to resume")
                    raise
                store.save_trial(folder, i, result, {
                    "participant": self.participant, "session": self.session, "task": task.name,
                    "task_index": ti, "assistant_key": key, "assistant_version": version or "original",
                    "assistant_label": study["assistants"][key].get("label", key) if key else None,
                    "finished_at": _now(), "compute_s": time.perf_counter() - t0})
                self.say(f"[vip.play] {self.participant} session {self.session} {task.name} trial {i}: "
                         f"{result.meta['crashes']} crashes, wall {result.meta['wall_s']:.2f} s"
                         + (f", {result.meta['disagreements']} disagreements" if task.mode == "coaching" else ""))
            state["events"].append({"at": _now(), "event": "task_done", "task": task.name})
            store.write_json(state_path, state)
            if self.on_task_done is not None:
                self.on_task_done({"participant": self.participant, "session": self.session, "task": task.name,
                                   "folder": str(folder), "assistant_key": key,
                                   "assistant_version": version or "original"})
        state["status"] = "finished"
        state.pop("current_task", None)
        state["events"].append({"at": _now(), "event": "finished"})
        store.write_json(state_path, state)
        return state

    @staticmethod
    def _describe(task: Task) -> str:
        return {"solo": "balance on your own",
                "assisted": "balance; arrows suggest a direction",
                "coaching": "the AI balances; push the stick the way you think is right"}[task.mode]
