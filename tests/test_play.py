"""Interactive VIP: rendering, dot coherence, input devices and the real-time lock (headless)."""
import os

os.environ["SDL_VIDEODRIVER"] = "dummy"
os.environ["SDL_AUDIODRIVER"] = "dummy"

import json  # noqa: E402
import math  # noqa: E402

import numpy as np  # noqa: E402
import pygame  # noqa: E402
import pytest  # noqa: E402

from vip.play.clock import FakeClock, RealClock  # noqa: E402
from vip.play.display import ARROW_RGB, HINT_RGB, KEYS, Display, DisplayParams, RandomDots  # noqa: E402
from vip.play.events import ScriptedEvents, axis_event, key_event  # noqa: E402
from vip.play.input import DeviceInput, PolicyInput  # noqa: E402
from vip.play.realtime import ACTOR_HUMAN_CUED, RealtimeTrial, TrialSpec  # noqa: E402
from vip.policies.analytic import PDAssistant, PDPilot  # noqa: E402
from vip.sim.log import COLUMNS  # noqa: E402
from vip.sim.physics import PhysicsParams  # noqa: E402


@pytest.fixture(scope="module", autouse=True)
def _pygame():
    pygame.init()
    yield
    pygame.quit()


def _count(img: np.ndarray, rgb) -> np.ndarray:
    return np.all(img == np.array(rgb, dtype=np.uint8), axis=-1)


@pytest.mark.parametrize("direction", [1, -1])
def test_screenshot_shows_dots_and_an_arrow(tmp_path, direction):
    d = Display(DisplayParams(mode="dots", n_dots=100, coherence_pct=50.0))
    d.start_trial(0.1, np.random.default_rng(1))
    d.frame(0.12, direction, 12.3)
    path = tmp_path / "frame.png"
    d.screenshot(path)
    img = np.transpose(pygame.surfarray.array3d(pygame.image.load(str(path))), (1, 0, 2))
    red = _count(img, ARROW_RGB)
    assert red.sum() > 800                                   # the arrow: head + shaft
    xs = np.flatnonzero(red.any(axis=0))
    assert (xs.min() > 300) if direction > 0 else (xs.max() < 300)
    black = _count(img, (0, 0, 0))
    black[:70, :] = False                                    # the "Time left" text line
    assert black.sum() > 8000                                # 100 discs of radius 10 (overlapping)
    rows = np.flatnonzero(black.any(axis=1))
    assert rows.min() >= 330 - 230 - 11 and rows.max() <= 330 + 230 + 11   # inside the dot field


def test_no_arrow_without_a_cue_and_pendulum_mode():
    d = Display(DisplayParams(mode="pendulum"))
    d.frame(0.2, 0, 5.0)
    img = d.pixels()
    assert _count(img, ARROW_RGB).sum() == 0
    assert _count(img, (0, 0, 0)).sum() > 1500               # base, rod, tip


def test_a_prompt_names_the_keys_at_the_bottom_of_the_window():
    d = Display(DisplayParams(mode="dots"))
    d.message(["solo trial 1", "Press space to start."])
    hint = _count(d.pixels(), HINT_RGB)
    rows = np.flatnonzero(hint.any(axis=1))
    assert hint.sum() > 300 and rows.min() > 600 - 80     # two lines under the prompt
    bare = Display(DisplayParams(mode="dots", keys=()))
    bare.message("Press space to start.")
    assert _count(bare.pixels(), HINT_RGB).sum() == 0
    assert "left / right arrow" in KEYS[0] and "Esc" in KEYS[1]


def test_the_command_prints_no_alsa_errors_or_pygame_banner(tmp_path):
    """SDL's audio is never opened (the VIP makes no sound), so ALSA has nothing to complain about."""
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in ("SDL_AUDIODRIVER", "PYGAME_HIDE_SUPPORT_PROMPT")}
    r = subprocess.run([sys.executable, "-m", "vip.play", "clock=fake", "prompts=false", "input.device=keyboard",
                        "duration_s=0.5", f"out_dir={tmp_path}", "survey=false"],
                       cwd=tmp_path, env={**env, "SDL_VIDEODRIVER": "dummy", "MLFLOW_DISABLE_TELEMETRY": "true"},
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-1500:]
    assert "ALSA" not in r.stdout + r.stderr and "pygame community" not in r.stdout
    assert r.stdout.strip().splitlines()[-1].startswith("[vip.play] solo trial 0")


@pytest.mark.parametrize("coherence", [50.0, 20.0, 80.0])
def test_displayed_dots_have_the_configured_coherence(coherence):
    """A displayed dot is coherent when it is exactly where the last frame's dot rotated by −Δθ
    would be; the measured share over 200 frames is within ±5 points of the config."""
    p = DisplayParams(mode="dots", n_dots=100, coherence_pct=coherence)
    d = Display(p)
    d.start_trial(0.0, np.random.default_rng(3))
    cx, cy = p.size_px / 2, p.field_center_y_px
    thetas = 0.3 * np.sin(np.linspace(0, 6, 201))
    d.frame(thetas[0], 0, 30.0)
    prev = d.last_dots_px.copy()
    shares = []
    for th0, th1 in zip(thetas[:-1], thetas[1:]):
        d.frame(th1, 0, 30.0)
        now = d.last_dots_px
        r = -(th1 - th0)
        c, s = math.cos(r), math.sin(r)
        rel = prev - [cx, cy]
        moved = rel @ np.array([[c, -s], [s, c]]) + [cx, cy]
        dist = np.linalg.norm(now[:, None, :] - moved[None, :, :], axis=-1).min(axis=1)
        shares.append(100.0 * np.mean(dist < 0.5))
        prev = now.copy()
    assert abs(np.mean(shares) - coherence) <= 5.0


def test_random_dots_rejects_bad_coherence():
    with pytest.raises(ValueError):
        RandomDots(100, 120.0, np.random.default_rng(0))


def test_keys_and_joystick_events_with_dead_zone():
    inp = DeviceInput(axis=0, dead_zone=0.1)
    pygame.event.clear()
    inp.handle([axis_event(pygame, 0.05)])
    assert inp.value() == 0.0                                # inside the dead zone
    inp.handle([axis_event(pygame, -0.6)])
    assert inp.value() == pytest.approx(-0.6)
    inp.handle([axis_event(pygame, 0.9, axis=1)])            # another axis is ignored
    assert inp.value() == pytest.approx(-0.6)
    inp.handle([key_event(pygame, True, "right")])
    assert inp.value() == 1.0                                # a held key wins over the stick
    inp.handle([key_event(pygame, True, "left")])
    assert inp.value() == 0.0                                # both keys cancel
    inp.handle([key_event(pygame, False, "right")])
    assert inp.value() == -1.0


def _script(t0, t1):
    """Right key during [0.5, 1.0) s, joystick at +0.4 during [1.5, 2) s, else released."""
    out = []
    for t, ev in ((0.5, key_event(pygame, True, "right")), (1.0, key_event(pygame, False, "right")),
                  (1.5, axis_event(pygame, 0.4)), (2.0, axis_event(pygame, 0.0))):
        if t0 < t <= t1 or (t0 == t1 == 0 and t == 0):
            out.append(ev)
    return out


def test_scripted_events_reach_the_logged_pilot_action():
    pygame.event.clear()
    clock = FakeClock()
    trial = RealtimeTrial(PhysicsParams(crash_angle_deg=89.0), TrialSpec(mode="solo", duration_s=2.5, prompts=False),
                          DeviceInput(), clock, ScriptedEvents(_script), display=None)
    r = trial.run()
    f = r.log.to_frame()
    assert tuple(f.columns) == COLUMNS and len(f) == 500
    t = f["t_s"].to_numpy()
    pa = f["pilot_action"].to_numpy()
    assert np.all(pa[(t > 0.55) & (t < 0.95)] == 1.0)
    assert np.allclose(pa[(t > 1.55) & (t < 1.95)], 0.4)
    assert np.all(pa[(t > 1.05) & (t < 1.45)] == 0.0)
    assert np.array_equal(f["d"].to_numpy(), np.clip(pa, -1, 1))


def test_realtime_lock_over_a_30_s_trial_on_a_simulated_clock():
    """6000 steps in 30 s of (simulated) clock time ± 1 %, also with slow, jittery frames."""
    clock = FakeClock(overshoot_s=0.03, seed=2)              # frames up to 30 ms late
    trial = RealtimeTrial(PhysicsParams(), TrialSpec(mode="assisted", duration_s=30.0, prompts=False, fps=60),
                          PolicyInput(PDPilot()), clock, ScriptedEvents(None), display=None, assistant=PDAssistant())
    t0 = clock.now()
    r = trial.run()
    wall = clock.now() - t0
    assert r.meta["n_steps"] == 6000 and r.log.n_steps == 6000
    assert abs(6000 - 200.0 * wall) <= 60
    assert abs(r.meta["wall_s"] - 30.0) <= 0.3
    assert r.meta["slip_s"] == 0.0
    assert r.meta["max_lag_steps"] < 1.0 + 1e-9              # never more than one step behind the clock
    assert r.meta["max_steps_per_frame_used"] > 200 / 60     # slow frames were caught up
    assert (r.log.actor == ACTOR_HUMAN_CUED).any()


def test_realtime_lock_on_the_real_clock_for_one_second():
    """The real clock drives the same loop: every step is done, and none before the clock says it
    is due (a lower bound only: how closely the loop keeps time on a loaded machine is a figure,
    not a test — `benchmarks/play.py`)."""
    trial = RealtimeTrial(PhysicsParams(), TrialSpec(mode="solo", duration_s=1.0, prompts=False, fps=60),
                          PolicyInput(PDPilot()), RealClock(), ScriptedEvents(None), display=Display(DisplayParams()))
    r = trial.run()
    assert r.meta["n_steps"] == r.log.n_steps == 200 and r.meta["clock"] == "RealClock"
    assert r.meta["wall_s"] >= 1.0 - 1e-6                    # the 200th step is due at 1 s of clock time


def _solo(clock, time_scale=1.0):
    return RealtimeTrial(PhysicsParams(), TrialSpec(mode="solo", duration_s=7.5, prompts=False, fps=60,
                                                    time_scale=time_scale),
                         PolicyInput(PDPilot()), clock, ScriptedEvents(None), display=None).run()


@pytest.mark.parametrize("overshoot_s", [0.0, 0.03])
def test_time_scale_slows_the_pendulum_against_the_clock(overshoot_s):
    """time_scale 0.25: 30 s of clock time advance 1500 steps (7.5 s of pendulum), also with
    frames up to 30 ms late; the physics is the real-time trial's, step for step."""
    clock = FakeClock(overshoot_s=overshoot_s, seed=4)
    r = _solo(clock, time_scale=0.25)
    assert r.meta["n_steps"] == r.log.n_steps == 1500 and r.meta["time_scale"] == 0.25
    # the last step is due at 30 s: it runs at the first frame from then on, whose wait ends the loop
    frame_s = 1 / 60 + overshoot_s
    assert 30.0 <= r.meta["wall_s"] == clock.now() <= 30.0 + 2 * frame_s + 1e-9
    assert r.meta["max_lag_steps"] < 1.0 + 1e-9 and r.meta["slip_s"] == 0.0
    real = _solo(FakeClock())
    assert real.meta["time_scale"] == 1.0 and 7.5 <= real.meta["wall_s"] <= 7.5 + 2 / 60 + 1e-9
    assert np.array_equal(real.log.theta_rad, r.log.theta_rad) and np.array_equal(real.log.d, r.log.d)


def test_time_scale_is_in_the_saved_trial_metadata(tmp_path):
    from vip.play import store

    store.save_trial(tmp_path, 0, _solo(FakeClock(), time_scale=0.5), {"task": "solo"})
    meta = json.loads((tmp_path / "trial_0.json").read_text())
    assert meta["time_scale"] == 0.5 and meta["physics_s"] == 7.5 and 15.0 <= meta["wall_s"] <= 15.0 + 2 / 60 + 1e-9


@pytest.mark.parametrize("bad", [0, -0.5, float("nan"), float("inf"), "fast", True])
def test_time_scale_must_be_a_positive_number(bad):
    with pytest.raises(ValueError, match=r"^play\.time_scale=.* is invalid: expected a number > 0"):
        TrialSpec(time_scale=bad)


def test_catch_trial_shows_random_arrows_regardless_of_the_trigger():
    trial = RealtimeTrial(PhysicsParams(), TrialSpec(mode="assisted", duration_s=5.0, prompts=False, catch=True),
                          PolicyInput(PDPilot()), FakeClock(), ScriptedEvents(None), assistant=PDAssistant())
    r = trial.run()
    cues = r.cues
    assert cues["catch"].mean() == pytest.approx(0.5, abs=0.1)
    both = cues.loc[cues["catch"], "arrow"]
    assert (both == 1).mean() == pytest.approx(0.5, abs=0.15)
    untriggered = ~r.log.triggered[0]
    assert (cues["arrow"].to_numpy()[untriggered & cues["catch"].to_numpy()] != 0).all()


def test_coaching_stores_disagreements_with_the_model_window():
    person = PDAssistant(kp=-0.3, kd=-0.12)                  # always pushes the opposite way
    trial = RealtimeTrial(PhysicsParams(), TrialSpec(mode="coaching", duration_s=3.0, prompts=False),
                          PolicyInput(person, dead_zone=0.01), FakeClock(), ScriptedEvents(None),
                          assistant=PDAssistant())
    r = trial.run()
    dis = r.disagreements
    assert r.meta["disagreements"] == len(dis["model_action"]) > 50
    assert dis["window"].shape == (len(dis["model_action"]), 1, 4)
    assert np.all(np.sign(dis["human_action"]) != np.sign(dis["model_action"]))
    f = r.log.to_frame()
    flagged = f[f["triggered"]]
    assert np.allclose(flagged["d"], -flagged["pilot_action"])   # person's direction, model's magnitude
    assert np.allclose(f.loc[~f["triggered"], "d"], f.loc[~f["triggered"], "pilot_action"])


def test_command_line_rejects_a_zero_time_scale_in_one_line(tmp_path):
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "vip.play", "time_scale=0", "headless=true", f"out_dir={tmp_path}"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == ["vip.play: error: play.time_scale=0 is invalid: expected a number > 0 "
                                             "(pendulum seconds per clock second; 1 = real time)"]


@pytest.mark.parametrize("override, message", [
    ("execute=lagging", "execute='lagging' is invalid: expected one of human, lagged, onset, ref"),
    ("follow.acceptance_prob=1.5", "follow.acceptance_prob=1.5 is invalid: expected a probability in [0, 1]"),
    ("bogus=1", "bogus is not a known key"),  # composed before anything starts (vip.cli.run_app)
])
def test_command_line_rejects_a_bad_executed_action_rule_in_one_line(tmp_path, override, message):
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "vip.play", override, "headless=true", f"out_dir={tmp_path}"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [f"vip.play: error: {message}"]
