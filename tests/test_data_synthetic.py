"""The synthetic human as a Policy: deterministic for a seed, stateful per row, plausible."""
from __future__ import annotations

import numpy as np
import pytest

from vip.data import synthetic
from vip.sim.policy import Policy
from vip.sim.engine import TrialParams, simulate
from vip.sim.physics import PhysicsParams

PYVIP = PhysicsParams()


def run(pilot, seed=0, n=3, duration_s=5.0):
    return simulate(PYVIP, TrialParams(n_trials=n, duration_s=duration_s, seed=seed), pilot)


def test_is_a_policy():
    assert isinstance(synthetic.human_pilot("good"), Policy)


def test_engine_run_is_deterministic_for_a_seed():
    a = run(synthetic.human_pilot("medium", person=1, seed=4))
    b = run(synthetic.human_pilot("medium", person=1, seed=4))
    np.testing.assert_array_equal(a.d, b.d)
    np.testing.assert_array_equal(a.theta_rad, b.theta_rad)
    c = run(synthetic.human_pilot("medium", person=1, seed=4), seed=1)
    assert not np.array_equal(a.d, c.d)


def test_person_parameters_depend_on_seed_group_and_index_only():
    assert synthetic.draw_person("bad", 2, 7) == synthetic.draw_person("bad", 2, 7)
    assert synthetic.draw_person("bad", 2, 7) != synthetic.draw_person("bad", 3, 7)
    assert synthetic.draw_person("bad", 2, 7) != synthetic.draw_person("bad", 2, 8)
    with pytest.raises(ValueError, match="group"):
        synthetic.human_pilot("expert")


def test_rows_are_independent_of_batch_composition():
    """Trial i of a population batch equals the same person run alone with the same stream."""
    people = [synthetic.draw_person(g, 0, 0) for g in synthetic.GROUP_NAMES]
    pop = run(synthetic.population_pilot(people, trials_per_person=1), n=3)
    solo = simulate(PYVIP, TrialParams(n_trials=1, duration_s=5.0, seed=0, first_trial=2),
                    synthetic.SyntheticHuman([people[2]]))
    np.testing.assert_array_equal(pop.d[2], solo.d[0])


def test_pulses_are_held_and_saturated():
    """Commands are pulses held for several updates (steps at onsets), never beyond ±1."""
    log = run(synthetic.human_pilot("good"), duration_s=10.0)
    d = log.d[:, ::4]  # the pilot's 50-Hz updates
    assert np.abs(d).max() <= 1.0
    jumps = np.abs(np.diff(d, axis=1)) > 0.1
    assert 0.02 < jumps.mean() < 0.4
    assert np.abs(d).mean() > 0.05


def test_state_is_reset_on_crash():
    pilot = synthetic.human_pilot("bad")
    pilot.reset(2, [np.random.default_rng(i) for i in range(2)])
    window = np.zeros((2, 1, 4))
    window[:, 0, 0] = 0.2
    for _ in range(10):
        pilot.act(window, np.arange(2))
    pilot.on_crash(np.array([1]))
    assert pilot.fresh.tolist() == [False, True]
    window[1, 0, 0] = -0.1
    pilot.act(window, np.arange(2))
    assert pilot.theta_hat[1] != pilot.theta_hat[0]
    assert not pilot.fresh.any()


def test_bad_people_crash_more_than_good_people():
    good = run(synthetic.population_pilot([synthetic.draw_person("good", i, 0) for i in range(4)], 2),
               n=8, duration_s=30.0)
    bad = run(synthetic.population_pilot([synthetic.draw_person("bad", i, 0) for i in range(4)], 2),
              n=8, duration_s=30.0)
    assert good.crash.sum() < bad.crash.sum()
    assert good.crash.sum() > 0  # disoriented people crash sometimes


def test_calibration_checks_detect_failures():
    from vip.data import calibration as cal
    import pandas as pd
    probs = {g: pd.DataFrame({"theta_lo_deg": [0, 5, 10], "theta_hi_deg": [5, 10, 15], "n": [500] * 3,
                              "p_destab": [0.3, 0.2, 0.1], "p_corrective": [0.6, 0.7, 0.8]})
             for g in synthetic.GROUP_NAMES}
    assert all(cal.checks(cal.PAPER.copy(), probs).values())
    worse = cal.PAPER.copy()
    worse.loc["good", "crashes"] = 30.0  # out of band and out of order
    probs["bad"]["p_destab"] = [0.1, 0.2, 0.3]
    result = cal.checks(worse, probs)
    assert not result["order Good < Medium < Bad: crashes"]
    assert not result["good: every metric within ±35% of the paper"]
    assert not result["bad: P(destabilizing) falls as |θ| grows"]
    assert result["medium: every metric within ±35% of the paper"]


@pytest.mark.slow
def test_population_reproduces_table_1(tmp_path):
    from vip.data import calibration as cal
    result = cal.report(seed=0, out_dir=tmp_path)
    assert all(result["checks"].values()), result["checks"]
    assert (tmp_path / "population.md").exists()
