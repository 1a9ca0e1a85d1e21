"""The study protocol driven headless by synthetic key and joystick events: files, resume, survey."""
import os

os.environ["SDL_VIDEODRIVER"] = "dummy"
os.environ["SDL_AUDIODRIVER"] = "dummy"

import json  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pygame  # noqa: E402
import pytest  # noqa: E402

from vip.hitl_sim import compose  # noqa: E402
from vip.play import store  # noqa: E402
from vip.play.clock import FakeClock  # noqa: E402
from vip.play.display import Display, DisplayParams  # noqa: E402
from vip.play.events import ScriptedEvents, axis_event, key_event  # noqa: E402
from vip.play.input import DeviceInput  # noqa: E402
from vip.play.protocol import Devices, SessionRunner, catch_trial_index, tasks_of  # noqa: E402
from vip.play.realtime import SessionInterrupted  # noqa: E402
from vip.play.survey import run_survey, scripted  # noqa: E402
from vip.sim.log import COLUMNS  # noqa: E402


@pytest.fixture(scope="module", autouse=True)
def _pygame():
    pygame.init()
    yield
    pygame.quit()


def _cfg(tmp_path, *more):
    return compose("play", ["+study=hitl_sim", f"study.out_dir={tmp_path}", "study.trial_duration_s=1.0",
                            "study.trials_per_task=2", "clock=fake", "headless=true", "pause_on_crash=true",
                            *more])


def pattern(escape_when=None):
    """Alternating right/left key presses every 0.3 s, joystick sweeps in between."""
    def script(t0, t1):
        out = []
        k0, k1 = int(np.floor(t0 / 0.15)), int(np.floor(t1 / 0.15))
        for k in range(k0 + 1, k1 + 1):
            phase = k % 6
            if phase == 0:
                out.append(key_event(pygame, True, "right"))
            elif phase == 1:
                out += [key_event(pygame, False, "right"), axis_event(pygame, -0.7)]
            elif phase == 2:
                out += [axis_event(pygame, 0.05)]            # dead zone
            elif phase == 3:
                out.append(key_event(pygame, True, "left"))
            elif phase == 4:
                out += [key_event(pygame, False, "left"), axis_event(pygame, 0.8)]
            else:
                out.append(axis_event(pygame, 0.0))
        if escape_when is not None and escape_when():
            out.append(key_event(pygame, True, "escape"))
        return out
    return script


def _devices(clock, script):
    pygame.event.clear()
    return Devices(human=DeviceInput(), clock=clock, events=ScriptedEvents(script, prompt_delay_s=0.2),
                   display=Display(DisplayParams(mode="dots", n_dots=100, coherence_pct=50.0)))


def test_scripted_session_1_writes_every_trial(tmp_path):
    cfg = _cfg(tmp_path)
    state = SessionRunner(cfg, "P01", 1, _devices(FakeClock(), pattern()), say=lambda m: None).run()
    assert state["status"] == "finished"
    sdir = tmp_path / "P01" / "session1"
    for task in ("solo", "assisted", "coaching"):
        for i in range(2):
            f = pd.read_parquet(sdir / task / f"trial_{i}.parquet")
            assert tuple(f.columns) == COLUMNS and len(f) == 200
            meta = json.loads((sdir / task / f"trial_{i}.json").read_text())
            assert meta["participant"] == "P01" and meta["task"] == task and meta["mode"] == task
            assert abs(meta["wall_s"] - 1.0) < 0.05
            assert (sdir / task / f"trial_{i}_cues.parquet").exists()
    solo = pd.read_parquet(sdir / "solo" / "trial_0.parquet")
    both = pd.concat([solo, pd.read_parquet(sdir / "solo" / "trial_1.parquet")])
    assert {-1.0, 1.0, -0.7, 0.8, 0.0} <= set(np.round(both["pilot_action"].unique(), 3))   # keys and stick
    assert solo["assistant_action"].isna().all()
    assisted = json.loads((sdir / "assisted" / "trial_0.json").read_text())
    assert assisted["assistant_key"] == "A" and assisted["assistant_label"] == "PD-soft"
    z = np.load(sdir / "coaching" / "trial_0_disagreements.npz")
    assert z["window"].shape[1:] == (1, 4) and len(z["model_action"]) == len(z["human_action"])
    assert np.all(np.sign(z["human_action"]) != np.sign(z["model_action"]))
    part = json.loads((tmp_path / "P01" / "participant.json").read_text())
    assert part["assignment"] == {"session1": "A", "session2": "B"}
    # solo and assisted trial i start from the same state (common random numbers)
    a0 = pd.read_parquet(sdir / "assisted" / "trial_0.parquet")
    assert solo["theta_deg"].iloc[0] == a0["theta_deg"].iloc[0]


def test_interrupted_session_resumes_at_the_task_it_stopped_in(tmp_path):
    cfg = _cfg(tmp_path)
    sdir = tmp_path / "P02" / "session1"
    clock = FakeClock()
    in_second_assisted_trial = lambda: store.trial_done(sdir / "assisted", 0)  # noqa: E731
    with pytest.raises(SessionInterrupted):
        SessionRunner(cfg, "P02", 1, _devices(clock, pattern(in_second_assisted_trial)), say=lambda m: None).run()
    state = json.loads((sdir / "state.json").read_text())
    assert state["status"] == "interrupted" and state["current_task"] == "assisted"
    assert store.trial_done(sdir / "solo", 1) and not store.trial_done(sdir / "assisted", 1)
    solo_mtime = (sdir / "solo" / "trial_0.json").stat().st_mtime_ns
    done_before = sorted(p.name for p in (sdir / "assisted").glob("trial_*.json"))
    state = SessionRunner(cfg, "P02", 1, _devices(FakeClock(), pattern()), say=lambda m: None).run()
    assert state["status"] == "finished"
    assert [e["event"] for e in state["events"]][:4] == ["start", "task_done", "interrupted", "resume"]
    assert (sdir / "solo" / "trial_0.json").stat().st_mtime_ns == solo_mtime     # not rerun
    for name in done_before:
        assert (sdir / "assisted" / name).exists()
    assert all(store.trial_done(sdir / t, i) for t in ("assisted", "coaching") for i in range(2))


def test_a_session_at_a_slowed_pace_records_it_in_every_trial(tmp_path):
    """`time_scale=0.5`: each 1-s (pendulum) trial takes 2 s of clock time, with its 200 steps."""
    SessionRunner(_cfg(tmp_path, "time_scale=0.5"), "P01", 1, _devices(FakeClock(), pattern()),
                  say=lambda m: None).run()
    metas = [json.loads(p.read_text()) for p in (tmp_path / "P01" / "session1").glob("*/trial_*.json")]
    assert len(metas) == 6
    for m in metas:
        assert m["time_scale"] == 0.5 and m["n_steps"] == 200 and abs(m["wall_s"] - 2.0) < 0.05


def test_an_invalid_time_scale_stops_the_session_before_it_starts(tmp_path):
    with pytest.raises(ValueError, match=r"^play\.time_scale=0 is invalid: expected a number > 0"):
        SessionRunner(_cfg(tmp_path, "time_scale=0"), "P01", 1, _devices(FakeClock(), pattern()))
    assert not (tmp_path / "P01").exists()


def test_catch_trials_option_marks_one_trial_per_assisted_task(tmp_path):
    cfg = _cfg(tmp_path)
    assert cfg["study"]["catch_trials"] is True
    SessionRunner(cfg, "P03", 1, _devices(FakeClock(), pattern()), say=lambda m: None).run()
    metas = [json.loads(p.read_text()) for p in (tmp_path / "P03" / "session1" / "assisted").glob("trial_*.json")]
    assert sum(m["catch"] for m in metas) == 1
    i = catch_trial_index(cfg["study"], "P03", 1, 1)
    cues = pd.read_parquet(tmp_path / "P03" / "session1" / "assisted" / f"trial_{i}_cues.parquet")
    assert 0.3 < cues["catch"].mean() < 0.7
    solo = [json.loads(p.read_text()) for p in (tmp_path / "P03" / "session1" / "solo").glob("trial_*.json")]
    assert not any(m["catch"] for m in solo)


def test_survey_is_stored_with_the_participants_runs(tmp_path):
    cfg = _cfg(tmp_path)
    study = cfg["study"]
    answers = ["4", "5", "x", "2", "3", "3", "1", "4", "2"]     # "x" is asked again
    out = run_survey(study, "P01", tmp_path, ask=scripted(answers), say=lambda m: None)
    saved = json.loads((tmp_path / "P01" / "survey.json").read_text())
    assert saved == json.loads(json.dumps(out))
    assert [(t["session"], t["task"], t["assistant_label"], t["assistant_version"]) for t in saved["tasks"]] == [
        (1, "assisted", "PD-soft", "original"), (2, "assisted_original", "PD-firm", "original"),
        (2, "assisted_finetuned", "PD-firm", "hitl")]
    assert [(t["impact"], t["trust"]) for t in saved["tasks"]] == [(4, 5), (2, 3), (3, 1)]
    assert saved["solo_self_rating"] == 4 and saved["preferred"]["task"] == "assisted_original"


def test_session_tasks_follow_the_paper():
    cfg = compose("play", ["+study=human_ai"])
    s1 = [(t.name, t.mode, t.assistant, t.version) for t in tasks_of(cfg["study"], 1)]
    s2 = [(t.name, t.mode, t.assistant, t.version) for t in tasks_of(cfg["study"], 2)]
    assert s1 == [("solo", "solo", None, None), ("assisted", "assisted", 1, None), ("coaching", "coaching", 1, None)]
    assert s2 == [("solo", "solo", None, None), ("assisted_original", "assisted", 2, None),
                  ("assisted_finetuned", "assisted", 2, "hitl")]
    a = cfg["study"]["assignment"]
    assert len(a) == 20 and all(v["session1"] != v["session2"] for v in a.values())
