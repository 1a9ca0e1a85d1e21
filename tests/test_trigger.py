"""The suggestion rule on hand-made sequences (vip.sim.trigger docstring)."""
import numpy as np
import pytest

from vip.sim.trigger import (ACTOR_ASSISTANT, ACTOR_PILOT, GateParams, RefFollower, SuggestionFollower,
                             make_follower, triggered)


def test_gate_with_and_without_predictor():
    th = np.radians([11.0, 13.0, 13.0, 16.0, -16.0])
    alarm = np.array([True, True, False, False, False])
    assert triggered(th, alarm, GateParams()).tolist() == [False, True, False, True, True]
    assert triggered(th, None, GateParams()).tolist() == [False, True, True, True, True]
    assert triggered(np.radians([12.0]), np.array([True]), GateParams()).tolist() == [False]  # strict


def run(trig, accept_u, tau_s=0.02, dt=0.005, noise=0.0, p=0.8, follow="lagged"):
    """One trial: pilot always 0.1, assistant output = step index (so we can see which was used)."""
    n_steps = len(trig)
    f = SuggestionFollower(1, p, dt, follow)
    hist = np.arange(n_steps, dtype=float)[None, :]
    out = []
    for n in range(n_steps):
        d, actor = f.execute(n, np.array([trig[n]]), np.array([0.1]), hist, np.array([accept_u[n]]),
                             np.array([noise]), np.array([tau_s]))
        out.append((float(d[0]), int(actor[0])))
    return out


def test_delay_then_suggestion_issued_delay_steps_earlier():
    trig = [False, True, True, True, True, True, True]
    out = run(trig, accept_u=[0.0] * 7, tau_s=0.02)  # δ = 4 steps; episode starts at step 1
    assert [a for _, a in out] == [ACTOR_PILOT] * 5 + [ACTOR_ASSISTANT] * 2
    assert out[5][0] == 1.0 and out[6][0] == 2.0  # a_{n−4}: issued at steps 1 and 2
    assert all(d == 0.1 for d, _ in out[:5])


def test_rejected_steps_use_the_pilot_and_noise_only_on_suggestions():
    trig = [True] * 6
    out = run(trig, accept_u=[0.0, 0.0, 0.9, 0.5, 0.85, 0.1], tau_s=0.01, noise=0.03)  # δ = 2
    assert out[2] == (0.1, ACTOR_PILOT)  # u ≥ 0.8 → pilot, no noise
    assert out[3] == (1.0 + 0.03, ACTOR_ASSISTANT)
    assert out[4] == (0.1, ACTOR_PILOT)
    assert out[5] == (3.0 + 0.03, ACTOR_ASSISTANT)


def test_new_episode_redraws_delay_and_restarts_the_wait():
    trig = [True, True, True, False, True, True, True]
    out = run(trig, accept_u=[0.0] * 7, tau_s=0.01)  # δ = 2
    assert [a for _, a in out] == [1, 1, 3, 1, 1, 1, 3]
    assert out[6][0] == 4.0  # issued at step 4, the new episode's first step


def test_end_episode_after_crash():
    f = SuggestionFollower(1, 1.0, 0.005)
    hist = np.zeros((1, 10))
    for n in range(3):
        f.execute(n, np.array([True]), np.zeros(1), hist, np.zeros(1), np.zeros(1), np.array([0.005]))
    f.end_episode(np.array([0]))
    _, actor = f.execute(3, np.array([True]), np.zeros(1), hist, np.zeros(1), np.zeros(1), np.array([0.005]))
    assert actor[0] == ACTOR_PILOT  # the reaction delay starts again


def test_onset_follow_waits_the_delay_once_then_executes_the_current_suggestion():
    trig = [False, True, True, True, True, True, True]
    out = run(trig, accept_u=[0.0] * 7, tau_s=0.02, follow="onset")  # δ = 4 steps from step 1
    assert [a for _, a in out] == [ACTOR_PILOT] * 5 + [ACTOR_ASSISTANT] * 2
    assert out[5][0] == 5.0 and out[6][0] == 6.0  # a_n, not a_{n−4}
    assert all(d == 0.1 for d, _ in out[:5])
    with pytest.raises(ValueError, match="follow='late'"):
        SuggestionFollower(1, 0.8, 0.005, "late")


def run_ref(trig, accept_u, tau_s, frame_rate_hz=100.0, noise=0.0, p=0.8, pilot_noise=True, crash_at=()):
    """One trial of the ref rule: pilot always 0.1, assistant output = step index."""
    n_steps = len(trig)
    f = RefFollower(1, p, frame_rate_hz, n_steps, pilot_noise)
    hist = np.arange(n_steps, dtype=float)[None, :]
    out = []
    for n in range(n_steps):
        d, actor = f.execute(n, np.array([trig[n]]), np.array([0.1]), hist, np.array([accept_u[n]]),
                             np.array([noise]), np.array([tau_s]))
        out.append((round(float(d[0]), 12), int(actor[0])))
        if n in crash_at:
            f.end_episode(np.array([0]))
    return out, f


def test_ref_first_trigger_after_the_delay_executes_the_current_suggestion_and_sets_t_ref():
    # 100 frames/s: t_n = n·10 ms. τ = 0.03 s; t_ref starts at 0, so at n = 5 (t = 0.05) the pilot has
    # already "reacted": the queue is empty → t_ref = 0.05 and the current suggestion a_5 is executed.
    out, f = run_ref([False] * 5 + [True] * 4, accept_u=[0.0] * 9, tau_s=0.03)
    assert out[5] == (5.0, ACTOR_ASSISTANT)
    assert f.t_ref_s[0] == pytest.approx(0.05)
    # n = 6, 7 (t − t_ref = 0.01, 0.02 < τ): still reacting, a_6 and a_7 queued, the pilot acts.
    assert out[6] == (0.1, ACTOR_PILOT) and out[7] == (0.1, ACTOR_PILOT)
    # n = 8 (t − t_ref = 0.03 ≥ τ), accepted, |Q| = 2: the head a_6 is dropped, a_7 executed.
    assert out[8] == (7.0, ACTOR_ASSISTANT)
    assert f.tail[0] - f.head[0] == 0


def test_ref_queue_drains_two_per_accepted_step_and_one_left_gives_the_current_suggestion():
    # τ = 0.045 s at 100 frames/s; t_ref = 0.0 at first; trigger from n = 0, which is still reacting
    # (0 − 0 < τ): a_0..a_4 queued (t = 0 … 0.04). n = 5: accepted, |Q| = 5 → drop a_0, execute a_1;
    # n = 6: drop a_2, execute a_3; n = 7: |Q| = 1 → drop a_4, execute a_7 (t_ref unchanged);
    # n = 8: Q empty → t_ref = 0.08, execute a_8; n = 9: reacting again.
    out, f = run_ref([True] * 10, accept_u=[0.0] * 10, tau_s=0.045)
    assert [a for _, a in out[:5]] == [ACTOR_PILOT] * 5
    assert [d for d, _ in out[5:9]] == [1.0, 3.0, 7.0, 8.0]
    assert out[9] == (0.1, ACTOR_PILOT)
    assert f.t_ref_s[0] == pytest.approx(0.08)


def test_ref_rejected_steps_and_pilot_noise():
    out, _ = run_ref([False, True, True], accept_u=[0.0, 0.95, 0.5], tau_s=0.0, noise=0.02)
    assert out[0] == (0.12, ACTOR_PILOT)  # not triggered: pilot + noise (REF's noise on the pilot)
    assert out[1] == (0.12, ACTOR_PILOT)  # reacted but u ≥ p: pilot + noise, nothing queued
    assert out[2] == (2.02, ACTOR_ASSISTANT)  # accepted, Q empty: a_2 + noise
    quiet, _ = run_ref([False, True], accept_u=[0.0, 0.95], tau_s=0.0, noise=0.02, pilot_noise=False)
    assert quiet[0] == (0.1, ACTOR_PILOT) and quiet[1] == (0.1, ACTOR_PILOT)


def test_ref_keeps_queue_and_t_ref_across_episodes_and_crashes_and_drops_the_crash_tick():
    # Reacting at n = 0, 1 (a_0, a_1 queued); not triggered at n = 2 (a crash frame: its tick is
    # discarded, so n = 3 has t = 0.02, not 0.03); at n = 3 (t − t_ref = 0.02 ≥ τ) the stale queue
    # from before the crash is drained: drop a_0, execute a_1.
    out, f = run_ref([True, True, False, True], accept_u=[0.0] * 4, tau_s=0.015, crash_at=(2,))
    assert [a for _, a in out[:3]] == [ACTOR_PILOT] * 3
    assert out[3] == (1.0, ACTOR_ASSISTANT)
    assert f.frames[0] == 3


def test_make_follower_names_every_rule():
    with pytest.raises(ValueError, match="lagged, onset, ref"):
        make_follower("bogus", 1, 0.8, 0.005, 10, 60.0, None)
    assert make_follower("ref", 1, 0.8, 0.005, 10, 60.0, None).pilot_noise is True
    assert make_follower("lagged", 1, 0.8, 0.005, 10, 60.0, None).pilot_noise is False
    assert make_follower("onset", 1, 0.8, 0.005, 10, 60.0, True).pilot_noise is True


def _random_run(follower, rng, n_steps, n_trials, tau_s=0.02, crash_p=0.01):
    """Drive `follower` with random triggers, acceptances, delays and crashes; the assistant's output
    at step n of trial b is the id b·n_steps + n, so an executed deflection names its suggestion.
    Returns the usable and triggered masks (trials × steps), the ids executed, and the follower."""
    ids = np.arange(n_trials * n_steps, dtype=float).reshape(n_trials, n_steps)
    usable = np.zeros((n_trials, n_steps), dtype=bool)
    triggered_steps = np.zeros((n_trials, n_steps), dtype=bool)
    executed = set()
    trig = np.zeros(n_trials, dtype=bool)
    for n in range(n_steps):
        # episodes: runs of triggered steps of random length
        trig = np.where(rng.uniform(size=n_trials) < 0.1, ~trig, trig)
        accept_u = rng.uniform(size=n_trials)
        tau = tau_s * (1 + rng.uniform(-0.2, 0.2, size=n_trials))
        usable[:, n] = follower.usable(n, trig, accept_u, tau)
        triggered_steps[:, n] = trig
        d, actor = follower.execute(n, trig, np.full(n_trials, -1.0), ids, accept_u, np.zeros(n_trials), tau)
        executed.update(d[actor == ACTOR_ASSISTANT].astype(int).tolist())
        crashed = np.flatnonzero(rng.uniform(size=n_trials) < crash_p)
        if crashed.size:
            follower.end_episode(crashed)
            trig[crashed] = False
    return usable, triggered_steps, executed, follower


@pytest.mark.parametrize("rate_hz", [200.0, 60.0, 20.0])
@pytest.mark.parametrize("p", [0.5, 0.8, 1.0])
def test_ref_usable_suggestions_are_exactly_the_ones_that_can_be_executed(rate_hz, p):
    """Every executed suggestion was usable when computed (so evaluating only the usable ones
    executes the same deflections), and every usable one was executed or is still queued at the
    end (so `usable` skips nothing it could have used: no suggestion is evaluated in vain but
    those the trial ended before)."""
    n_steps, n_trials = 1500, 6
    usable, trig, executed, f = _random_run(RefFollower(n_trials, p, rate_hz, n_steps),
                                            np.random.default_rng(7), n_steps, n_trials, tau_s=5 / rate_hz)
    marked = set(np.flatnonzero(usable.ravel()).tolist())
    assert executed <= marked
    queued = {int(f.queue[b, k]) for b in range(n_trials) for k in range(f.head[b], f.tail[b])}
    assert marked - executed <= queued
    assert len(executed) > 100
    assert not usable[~trig].any() and usable.sum() < 0.9 * trig.sum()  # fewer than the triggered steps


def test_ref_usable_skips_the_drained_part_of_the_queue():
    """One trial triggered throughout, every step accepted, τ = 4 frames: four pushes (offsets 0–3:
    only 1 and 3 can be executed), two double pops (not usable), then an empty queue: a_n again."""
    f = RefFollower(1, 1.0, 200.0, 20)
    hist = np.arange(20, dtype=float)[None, :]
    marks, used = [], []
    for n in range(8):
        one = np.array([True])
        marks.append(bool(f.usable(n, one, np.array([0.0]), np.array([0.02]))[0]))
        d, actor = f.execute(n, one, np.array([0.1]), hist, np.array([0.0]), np.array([0.0]), np.array([0.02]))
        used.append(float(d[0]) if actor[0] == ACTOR_ASSISTANT else None)
    assert used[:7] == [None, None, None, None, 1.0, 3.0, 6.0]
    assert marks[:7] == [False, True, False, True, False, False, True]


@pytest.mark.parametrize("follow", ["lagged", "onset"])
def test_physics_time_rules_mark_every_executed_suggestion_usable(follow):
    """onset: usable exactly where a_n is executed; lagged: every triggered step (a_n may be
    executed δ steps later)."""
    n_steps, n_trials = 1500, 6
    f = SuggestionFollower(n_trials, 0.8, 0.005, follow)
    usable, trig, executed, _ = _random_run(f, np.random.default_rng(3), n_steps, n_trials)
    marked = set(np.flatnonzero(usable.ravel()).tolist())
    assert executed <= marked and len(executed) > 100
    if follow == "onset":
        assert marked == executed and usable.sum() < 0.9 * trig.sum()
    else:
        assert np.array_equal(usable, trig)
