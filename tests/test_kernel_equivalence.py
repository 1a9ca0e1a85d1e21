"""One co-performance kernel: the lockstep engine and the real-time loop execute, log and reset
alike.

A seeded, noisy PD pilot (it crashes now and then) and a PD assistant fly the same trials through
`vip.sim.engine.simulate` and through `vip.play.realtime.RealtimeTrial` (a simulated clock with
late frames, no display, `execute` = the engine's follow rule): the executed actions, the actors
and every array of the trial log are identical, crashes mid-trial and the gated crash predictor
included. Follow settings other than the defaults show that they reach the loop."""
import dataclasses
import os

os.environ["SDL_VIDEODRIVER"] = "dummy"
os.environ["SDL_AUDIODRIVER"] = "dummy"

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pygame  # noqa: E402
import pytest  # noqa: E402

from tests.stand_ins import AnglePredictor  # noqa: E402
from vip.config import ConfigError, trial_params  # noqa: E402
from vip.play.clock import FakeClock  # noqa: E402
from vip.play.events import ScriptedEvents  # noqa: E402
from vip.play.input import DeviceInput, PolicyInput  # noqa: E402
from vip.play.realtime import RealtimeTrial, TrialSpec  # noqa: E402
from vip.policies.analytic import PDAssistant, PDPilot  # noqa: E402
from vip.sim.engine import CrashGate, TrialParams, simulate  # noqa: E402
from vip.sim.log import TrialLog  # noqa: E402
from vip.sim.physics import PhysicsParams  # noqa: E402
from vip.sim.trigger import ACTOR_ASSISTANT  # noqa: E402

P = PhysicsParams()
N_TRIALS, DURATION_S, SEED = 3, 8.0, 3
FOLLOW = {"acceptance_prob": 0.7, "reaction_delay_s": 0.3, "reaction_delay_jitter_s": 0.04,
          "execution_noise": 0.04, "ref_frame_rate_hz": 40.0}
ARRAYS = [f.name for f in dataclasses.fields(TrialLog) if isinstance(getattr(TrialLog.empty(1, 1, 0.005), f.name), np.ndarray)]


@pytest.fixture(scope="module", autouse=True)
def _pygame():
    pygame.init()
    yield
    pygame.quit()


def pilot():
    return PDPilot(kp=0.25, kd=0.02, delay_s=0.4, noise_sd=0.3)


def engine(follow, gated, evaluate="always", assistant=True, **settings):
    trial = TrialParams(n_trials=N_TRIALS, duration_s=DURATION_S, seed=SEED, follow=follow,
                        assistant_evaluate=evaluate, **{**FOLLOW, **settings})
    return simulate(P, trial, pilot(), PDAssistant() if assistant else None,
                    CrashGate(AnglePredictor()) if gated else None)


def realtime(follow, gated, i, mode="assisted", **settings):
    spec = TrialSpec(mode=mode, duration_s=DURATION_S, seed=SEED, trial_index=i, prompts=False, fps=30,
                     execute=follow, follow={**FOLLOW, **settings})
    return RealtimeTrial(P, spec, PolicyInput(pilot()), FakeClock(overshoot_s=0.02, seed=i), ScriptedEvents(None),
                         assistant=PDAssistant() if mode != "solo" else None,
                         crash_predictor=AnglePredictor() if gated else None).run()


def assert_rows_equal(log: TrialLog, row: int, other: TrialLog, skip=()):
    for name in ARRAYS:
        if name in skip:
            continue
        x, y = getattr(log, name)[row], getattr(other, name)[0]
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), (name, np.flatnonzero(~((x == y) | (x != x))))


@pytest.mark.parametrize("gated", [False, True], ids=["angle_gate", "crash_predictor"])
@pytest.mark.parametrize("follow", ["lagged", "onset", "ref"])
def test_realtime_trials_are_the_engine_rows(follow, gated):
    sim = engine(follow, gated)
    for i in range(N_TRIALS):
        r = realtime(follow, gated, i)
        assert r.meta["execute"] == follow and r.meta["frames"] < r.meta["n_steps"]  # several steps per frame
        assert_rows_equal(sim, i, r.log)
    # what makes the comparison able to fail: suggestions executed and ignored, crashes inside
    # suggestion episodes, and the predictor deciding where the angle alone would not
    assert (sim.actor == ACTOR_ASSISTANT).any() and (sim.triggered & (sim.actor == 1)).any()
    assert sim.crash.sum() >= 2 and (sim.crash & sim.triggered).any()
    if gated:
        assert np.isfinite(sim.crash_prob).any()
        deg = np.abs(np.degrees(sim.theta_rad))
        assert (sim.triggered & (deg <= 15)).any() and (~sim.triggered & (deg > 12)).any()


@pytest.mark.parametrize("follow", ["lagged", "ref"])
def test_gated_engine_executes_what_the_realtime_loop_executes(follow):
    """The engine's lazy assistant (`assistant_evaluate: gated`) is invisible but in its NaNs: the
    real-time loop evaluates the assistant at every update, the rest of the log is the same."""
    sim = engine(follow, True, evaluate="gated", pilot_noise=True)
    for i in range(N_TRIALS):
        r = realtime(follow, True, i, pilot_noise=True)
        assert_rows_equal(sim, i, r.log, skip=("assistant_action",))
        seen = ~np.isnan(sim.assistant_action[i])
        assert np.array_equal(sim.assistant_action[i][seen], r.log.assistant_action[0][seen])
    assert np.isnan(sim.assistant_action).mean() > 0.1


def test_a_solo_trial_is_the_engines_solo_cell():
    sim = engine("ref", True, assistant=False)
    for i in range(N_TRIALS):
        assert_rows_equal(sim, i, realtime("ref", True, i, mode="solo").log)
    assert (sim.actor == 1).all() and sim.crash.any()


def test_a_simulated_session_executes_by_the_configured_rule(tmp_path):
    """`execute` and `follow` from the command line reach every trial of a study session (the path
    `vip.hitl_sim` takes): its assisted trial files are the engine's trials for the session's seed."""
    from vip.hitl_sim import compose
    from vip.play.protocol import Devices, SessionRunner, session_seed

    cfg = compose("play", ["+study=hitl_sim", f"study.out_dir={tmp_path}", "study.trial_duration_s=4.0",
                           "study.trials_per_task=2", "clock=fake", "prompts=false", "execute=onset",
                           "follow.acceptance_prob=0.6", "follow.execution_noise=0.02"])
    dev = Devices(human=PolicyInput(pilot()), clock=FakeClock(), events=ScriptedEvents(None))
    SessionRunner(cfg, "P01", 1, dev, say=lambda m: None).run()
    a = cfg["study"]["assistants"]["A"]["policy"]
    trial = TrialParams(n_trials=2, duration_s=4.0, seed=session_seed(cfg["study"], "P01", 1), follow="onset",
                        acceptance_prob=0.6, execution_noise=0.02, assistant_evaluate="always")
    expected = simulate(P, trial, pilot(), PDAssistant(kp=a["kp"], kd=a["kd"])).to_frame()
    files = pd.concat([pd.read_parquet(tmp_path / "P01" / "session1" / "assisted" / f"trial_{i}.parquet")
                       for i in range(2)], ignore_index=True)
    pd.testing.assert_frame_equal(files, expected, check_exact=True)
    assert (expected["actor"] == ACTOR_ASSISTANT).any()


def test_the_follow_settings_are_checked_as_trial_settings_are():
    with pytest.raises(ConfigError) as trial_error:
        trial_params({"acceptance_prob": 1.5})
    with pytest.raises(ConfigError) as follow_error:
        TrialSpec(execute="ref", follow={"acceptance_prob": 1.5})
    assert str(follow_error.value) == str(trial_error.value).replace("trial.", "follow.", 1)
    with pytest.raises(ConfigError, match=r"^execute='lagging' is invalid: expected one of human, lagged, onset, ref$"):
        TrialSpec(execute="lagging")
    with pytest.raises(ConfigError, match=r"^follow\.follow is not a known key"):
        TrialSpec(follow={"follow": "ref"})
    with pytest.raises(ValueError, match="execute='ref' needs a simulated pilot"):
        RealtimeTrial(P, TrialSpec(execute="ref"), DeviceInput(), FakeClock(), ScriptedEvents(None))
