"""Lockstep engine: determinism, common random numbers, windows at each policy's own rate,
several cells in one call."""
import dataclasses

import numpy as np
import pytest

from tests.stand_ins import AnglePredictor
from vip.data.synthetic import human_pilot
from vip.policies.analytic import PDAssistant, PDPilot
from vip.sim.policy import D, OMEGA, THETA, StatelessPolicy, window_samples
from vip.sim.engine import CrashGate, TrialParams, simulate, simulate_cells
from vip.sim.log import TrialLog
from vip.sim.physics import PhysicsParams

P = PhysicsParams()


class Recorder(StatelessPolicy):
    """Records every window it is handed; outputs a constant."""

    def __init__(self, rate_hz, window_s, out=0.0, include_current=True):
        self.sample_rate_hz, self.window_s, self.future_s = rate_hz, window_s, 0.0
        self._w = window_samples(window_s, rate_hz, include_current)
        self.out, self.calls, self.name = out, [], "recorder"

    @property
    def window_samples(self):
        return self._w

    def act(self, window, rows):
        self.calls.append((window.copy(), rows.copy()))
        return np.full(len(rows), self.out)


def test_same_seed_same_log_and_different_seed_differs():
    a = simulate(P, TrialParams(n_trials=2, duration_s=3, seed=5), PDPilot(), PDAssistant())
    b = simulate(P, TrialParams(n_trials=2, duration_s=3, seed=5), PDPilot(), PDAssistant())
    c = simulate(P, TrialParams(n_trials=2, duration_s=3, seed=6), PDPilot(), PDAssistant())
    assert a.to_frame().equals(b.to_frame())
    assert not np.allclose(a.theta_rad, c.theta_rad)


def test_trial_i_pairs_across_cells_and_batch_sizes():
    lagged = TrialParams(n_trials=3, duration_s=2, seed=1, follow="lagged")
    solo = simulate(P, lagged, PDPilot())
    helped = simulate(P, lagged, PDPilot(), PDAssistant())
    assert np.array_equal(solo.theta_rad[:, 0], helped.theta_rad[:, 0])
    # before any suggestion is executed the two cells are step-for-step identical (same pilot noise)
    first = np.argmax(helped.actor[0] == 3) if (helped.actor[0] == 3).any() else helped.n_steps
    assert first > 10 and np.array_equal(solo.d[0, :first], helped.d[0, :first])
    # under ref the assisted pilot's own actions carry REF's execution noise from the first step
    ref = simulate(P, dataclasses.replace(lagged, follow="ref"), PDPilot(), PDAssistant())
    gap = np.abs(ref.d[0, :10] - solo.d[0, :10])
    assert np.array_equal(ref.theta_rad[:, 0], solo.theta_rad[:, 0]) and 0 < gap.max() <= 0.05
    # trial 2 of a 3-trial batch == trial 0 of a batch starting at trial 2
    alone = simulate(P, TrialParams(n_trials=1, duration_s=2, seed=1, first_trial=2), PDPilot())
    assert np.array_equal(alone.theta_rad[0], solo.theta_rad[2])


def test_fifty_hz_window_of_eleven_samples_twenty_ms_apart():
    rec = Recorder(50.0, 0.2, out=0.05)
    log = simulate(P, TrialParams(n_trials=2, duration_s=1.0, seed=0), rec)
    assert len(rec.calls) == 50  # every 4th 5-ms step
    w, rows = rec.calls[30]  # update at step 120
    assert w.shape == (2, 11, 4) and rows.tolist() == [0, 1]
    steps = 120 - 4 * np.arange(10, -1, -1)
    assert np.allclose(w[:, :, THETA], log.theta_rad[:, steps])
    assert np.allclose(w[:, :, OMEGA], log.omega_rad_s[:, steps])  # ω in its own column
    assert np.allclose(w[:, :, D], log.d[:, steps - 1])  # deflection executed on the step before
    assert not np.allclose(w[:, :, THETA], w[:, :, OMEGA])


def test_window_after_a_crash_holds_only_the_reset_state():
    pilot = Recorder(200.0, 0.05, out=1.0)  # full deflection: crashes quickly
    log = simulate(P, TrialParams(n_trials=1, duration_s=2.0, seed=0), pilot)
    crash_steps = np.flatnonzero(log.crash[0])
    assert crash_steps.size >= 1
    n = crash_steps[0] + 1  # first step from the reset state
    w, _ = pilot.calls[n]
    assert np.allclose(w[0, :, THETA], log.theta_rad[0, n]) and np.allclose(w[0, :, OMEGA], 0.0)
    assert log.reset[0, n] and log.reset[0, 0]
    assert np.all(np.abs(np.degrees(log.theta_rad[0])) < 60.0)  # beyond-limit states are not rows


def test_gated_crash_predictor_is_evaluated_only_where_it_can_change_the_decision():
    pred = Recorder(50.0, 1.0, out=0.9, include_current=False)
    log = simulate(P, TrialParams(n_trials=3, duration_s=10, seed=0), PDPilot(), PDAssistant(),
                   CrashGate(pred, evaluate="gated"))
    assert all(w.shape[1] == 50 for w, _ in pred.calls)
    deg = np.abs(np.degrees(log.theta_rad))
    evaluated = ~np.isnan(log.crash_prob)
    upd = np.arange(log.n_steps) % 4 == 0
    assert evaluated.any()
    assert np.all((deg[evaluated] > 12) & (deg[evaluated] <= 15) | ~upd[None, :].repeat(3, 0)[evaluated])
    inside = (deg > 12) & (deg <= 15) & upd[None, :]
    assert np.all(evaluated[inside])
    full = Recorder(50.0, 1.0, out=0.9, include_current=False)
    log2 = simulate(P, TrialParams(n_trials=3, duration_s=10, seed=0), PDPilot(), PDAssistant(),
                    CrashGate(full, evaluate="always"))
    assert not np.isnan(log2.crash_prob).any()
    assert len(full.calls) == 10 * 50


def test_no_assistant_means_the_pilot_always_acts():
    log = simulate(P, TrialParams(n_trials=2, duration_s=2, seed=0), PDPilot())
    assert np.all(log.actor == 1)
    assert np.isnan(log.assistant_action).all()


@pytest.mark.parametrize("n", [1, 7])
def test_shapes(n):
    log = simulate(P, TrialParams(n_trials=n, duration_s=0.5), PDPilot())
    assert log.theta_rad.shape == (n, 100)
    assert len(log.to_frame()) == n * 100


class RowsRecorder(PDAssistant):
    """A PD assistant that keeps, per update, the rows it was asked about and its reset size."""

    def reset(self, n_trials, rngs):
        super().reset(n_trials, rngs)
        self.reset_sizes = getattr(self, "reset_sizes", []) + [(n_trials, len(rngs))]
        self.seen, self.crashed = set(), set()

    def act(self, window, rows):
        assert window.shape[0] == len(rows)
        self.seen.update(rows.tolist())
        return super().act(window, rows)

    def on_crash(self, rows):
        self.crashed.update(rows.tolist())


def assert_logs_equal(a: TrialLog, b: TrialLog):
    for f in dataclasses.fields(TrialLog):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.shape == y.shape, f.name
            assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), f.name
        else:
            assert x == y, f.name


ASSISTANTS = [lambda: None, lambda: PDAssistant(), lambda: PDAssistant(kp=0.6, kd=0.05),
              lambda: None, lambda: PDAssistant(kp=0.1, kd=0.3, sample_rate_hz=200.0)]
PILOTS = {"pd": lambda: PDPilot(kp=0.5, kd=0.15, delay_s=0.36, noise_sd=0.15),
          "human": lambda: human_pilot("bad", person=1)}


@pytest.mark.parametrize("pilot", sorted(PILOTS))
@pytest.mark.parametrize("evaluate", ["gated", "always", None])
def test_batched_cells_equal_separate_cells(pilot, evaluate):
    trial = TrialParams(n_trials=3, duration_s=8, seed=11, first_trial=2)
    gate = (lambda: CrashGate(AnglePredictor(), evaluate=evaluate)) if evaluate else (lambda: None)
    batched = simulate_cells(P, trial, PILOTS[pilot](), [make() for make in ASSISTANTS], gate())
    assert len(batched) == len(ASSISTANTS)
    for c, make in enumerate(ASSISTANTS):
        alone = simulate(P, trial, PILOTS[pilot](), make(), gate())
        assert_logs_equal(batched[c], alone)
    # the comparison can fail: cells really differ, and assistance really happened
    assert not np.array_equal(batched[0].theta_rad, batched[1].theta_rad)
    assert (batched[1].actor == 3).any() and (batched[4].actor == 3).any()
    assert (batched[0].actor == 1).all() and np.isnan(batched[3].assistant_action).all()
    assert batched[0].crash.any()  # crashes and resets inside a batch are exercised too


def test_each_assistant_sees_only_its_own_rows_by_global_index():
    trial = TrialParams(n_trials=2, duration_s=6, seed=0)
    rec = [RowsRecorder(kp=3.0, kd=0.0), RowsRecorder(kp=3.0, kd=0.0)]  # over-corrects: crashes
    logs = simulate_cells(P, trial, PDPilot(delay_s=0.45), [None, rec[0], rec[1]])
    assert rec[0].reset_sizes == [(6, 6)] and rec[1].reset_sizes == [(6, 6)]
    assert rec[0].seen == {2, 3} and rec[1].seen == {4, 5}
    assert rec[1].crashed and rec[1].crashed <= {4, 5}
    assert rec[1].crashed == {4 + i for i in np.flatnonzero(logs[2].crash.any(axis=1))}


def test_shared_policy_objects_serve_all_their_cells_in_one_call_per_update():
    """Cells of two pilots and two assistants: each object is called once per update for all the
    rows of its cells, and every cell's log is the one it gets alone."""
    trial = TrialParams(n_trials=2, duration_s=5, seed=4, assistant_evaluate="always")
    pd_pilot, human = PILOTS["pd"](), PILOTS["human"]()
    helper, stiff = RowsRecorder(), RowsRecorder(kp=0.6, kd=0.05, sample_rate_hz=100.0)
    calls = {id(helper): 0, id(stiff): 0}
    for a in (helper, stiff):
        def counted(window, rows, a=a, act=a.act):
            calls[id(a)] += 1
            return act(window, rows)
        a.act = counted
    cells = [(pd_pilot, None), (pd_pilot, helper), (pd_pilot, stiff), (human, None), (human, helper),
             (human, stiff)]
    gate = CrashGate(AnglePredictor())
    logs = simulate_cells(P, trial, [q for q, _ in cells], [a for _, a in cells], gate)
    assert helper.seen == {2, 3, 8, 9} and stiff.seen == {4, 5, 10, 11}
    assert calls == {id(helper): 5 * 50, id(stiff): 5 * 100}  # once per update, not once per cell
    assert helper.reset_sizes == [(12, 12)]
    alone = [(PILOTS["pd"], None), (PILOTS["pd"], PDAssistant), (PILOTS["pd"], lambda: PDAssistant(
        kp=0.6, kd=0.05, sample_rate_hz=100.0)), (PILOTS["human"], None), (PILOTS["human"], PDAssistant),
        (PILOTS["human"], lambda: PDAssistant(kp=0.6, kd=0.05, sample_rate_hz=100.0))]
    for c, (make_pilot, make_assistant) in enumerate(alone):
        a = make_assistant() if make_assistant else None
        assert_logs_equal(logs[c], simulate(P, trial, make_pilot(), a, CrashGate(AnglePredictor())))
    assert not np.array_equal(logs[1].d, logs[4].d)  # the two pilots really differ
    assert (logs[1].actor == 3).any() and (logs[5].actor == 3).any()


RULES = [dict(follow="ref"), dict(follow="lagged", reaction_delay_s=0.1), dict(follow="onset", acceptance_prob=1.0),
         dict(follow="ref", ref_frame_rate_hz=20.0),
         dict(follow="lagged", reaction_delay_s=0.0, reaction_delay_jitter_s=0.0, pilot_noise=True)]


@pytest.mark.parametrize("pilot", sorted(PILOTS))
def test_cells_of_several_rules_in_one_call_equal_each_rule_alone(pilot):
    """Solo and assisted cells under five pilot-response rules, interleaved in one call (so no
    rule's rows are contiguous): every cell's log is the one its rule gives in a call of its own."""
    base = dict(n_trials=3, duration_s=8, seed=5, first_trial=1)
    makers = ASSISTANTS[:3]  # solo and two PD assistants, each one object serving every rule's cell
    shared = [make() for make in makers]
    cells = [(rule, k) for k in range(len(makers)) for rule in RULES]
    logs = simulate_cells(P, [TrialParams(**base, **rule) for rule, _ in cells], PILOTS[pilot](),
                          [shared[k] for _, k in cells], CrashGate(AnglePredictor()))
    for c, (rule, k) in enumerate(cells):
        alone = simulate(P, TrialParams(**base, **rule), PILOTS[pilot](), makers[k](), CrashGate(AnglePredictor()))
        assert_logs_equal(logs[c], alone)
    # the comparison can fail: the rules really differ, and assistance happened under each
    assisted = logs[len(RULES):2 * len(RULES)]
    assert len({log.d.tobytes() for log in assisted}) == len(RULES)
    assert all((log.actor == 3).any() for log in assisted)


def test_cells_simulated_together_share_trials_seed_and_duration():
    with pytest.raises(ValueError, match="must share n_trials"):
        simulate_cells(P, [TrialParams(n_trials=1, duration_s=0.1), TrialParams(n_trials=2, duration_s=0.1)],
                       PDPilot(), [None, None])
    with pytest.raises(ValueError, match="2 trial parameter sets for 3 cells"):
        simulate_cells(P, [TrialParams(n_trials=1, duration_s=0.1)] * 2, PDPilot(), [None, None, None])


def test_a_pilot_object_cannot_also_be_an_assistant():
    q = PDPilot()
    with pytest.raises(ValueError, match="both a pilot and an assistant"):
        simulate_cells(P, TrialParams(n_trials=1, duration_s=0.1), q, [None, q])
    with pytest.raises(ValueError, match="2 pilots for 3 cells"):
        simulate_cells(P, TrialParams(n_trials=1, duration_s=0.1), [q, q], [None, None, None])


@pytest.mark.parametrize("follow,tau_s", [("lagged", 0.4), ("lagged", 0.0), ("onset", 0.4), ("ref", 0.4),
                                          ("ref", 0.0)])
def test_executed_actions_rebuild_from_the_log_and_the_engine_draws(follow, tau_s):
    """d, the actor and the trigger of every step follow from the logged pilot and assistant outputs
    and the trial's engine draws through the rule (τ/dt non-integer by jitter, crashes mid-episode)."""
    from vip.sim import physics
    from vip.sim.engine import engine_draws, trial_generators
    from vip.sim.trigger import GateParams, make_follower, triggered

    trial = TrialParams(n_trials=3, duration_s=6, seed=3, follow=follow, reaction_delay_s=tau_s,
                        reaction_delay_jitter_s=min(0.05, tau_s))
    pilot = PDPilot(kp=0.25, kd=0.02, delay_s=0.4, noise_sd=0.3)  # crashes now and then
    log = simulate(P, trial, pilot, PDAssistant())
    assert log.crash.sum() >= 2 and (log.crash & log.triggered).any()  # crashes mid-episode
    N = log.n_steps
    _, _, accept_u, noise, tau = engine_draws(P, trial, [trial_generators(3, i)["engine"] for i in range(3)], N)
    f = make_follower(follow, 3, trial.acceptance_prob, P.dt_s, N, trial.ref_frame_rate_hz, trial.pilot_noise)
    assert np.array_equal(log.triggered, np.stack([triggered(log.theta_rad[:, n], None, GateParams())
                                                   for n in range(N)], axis=1))
    for n in range(N):
        d, actor = f.execute(n, log.triggered[:, n], log.pilot_action[:, n], log.assistant_action,
                             accept_u[:, n], noise[:, n], tau[:, n])
        assert np.array_equal(physics.clip_unit(d), log.d[:, n]), n
        assert np.array_equal(actor, log.actor[:, n]), n
        if log.crash[:, n].any():
            f.end_episode(np.flatnonzero(log.crash[:, n]))
    assert (log.actor == 3).any() and (log.actor == 1).any()


@pytest.mark.parametrize("mode", ["gated", "usable"])
@pytest.mark.parametrize("follow", ["lagged", "onset", "ref"])
def test_lazy_assistants_execute_exactly_what_full_evaluation_executes(follow, mode):
    """Work not done is invisible: every column but assistant_action is identical, and
    assistant_action is NaN exactly where the assistant was not evaluated — under gated (and
    under usable with lagged) on untriggered steps only, under usable with onset and ref also on
    triggered steps whose suggestion the rule cannot execute (`vip.sim.trigger`, usable)."""
    pilot = lambda: PDPilot(kp=0.25, kd=0.02, delay_s=0.4, noise_sd=0.3)  # noqa: E731  crashes now and then
    assistants = [PDAssistant(), None, PDAssistant(kp=0.6, kd=0.05, sample_rate_hz=200.0)]
    logs = {}
    for m in (mode, "always"):
        trial = TrialParams(n_trials=3, duration_s=8, seed=2, follow=follow, assistant_evaluate=m)
        logs[m] = simulate_cells(P, trial, pilot(), [PDAssistant(), None, PDAssistant(kp=0.6, kd=0.05,
                                                                                     sample_rate_hz=200.0)])
    strict = mode == "usable" and follow != "lagged"
    for g, a in zip(logs[mode], logs["always"]):
        for f in dataclasses.fields(TrialLog):
            x, y = getattr(g, f.name), getattr(a, f.name)
            if f.name == "assistant_action":
                seen = ~np.isnan(x)
                assert np.array_equal(x[seen], y[seen])
                if not strict:
                    assert seen[g.triggered].all() or np.isnan(y).all()
                elif follow == "onset":  # executes the current suggestion
                    assert seen[g.actor == 3].all()
            elif isinstance(x, np.ndarray):
                assert np.array_equal(x, y, equal_nan=True), f.name
    helped = logs[mode][0]
    assert helped.crash.any() and helped.triggered.any()
    assert np.isnan(helped.assistant_action).mean() > 0.1  # updates skipped
    skipped = np.isnan(helped.assistant_action[helped.triggered]).mean()
    assert skipped > 0.05 if strict else skipped == 0  # triggered, but not usable
    assert len(assistants) == 3


class CountingPD(PDAssistant):
    def __init__(self):
        super().__init__()
        self.rows_evaluated = 0

    def act(self, window, rows):
        self.rows_evaluated += len(rows)
        return super().act(window, rows)


def test_gated_assistant_is_called_on_fewer_rows_and_impure_ones_always():
    counts = {}
    for mode in ("usable", "gated", "always"):
        a = CountingPD()
        simulate(P, TrialParams(n_trials=4, duration_s=5, seed=0, assistant_evaluate=mode), PDPilot(), a)
        counts[mode] = a.rows_evaluated
    assert counts["always"] == 4 * 250  # 50 Hz × 5 s × 4 trials
    assert 0 < counts["usable"] < counts["gated"] < counts["always"]
    impure = CountingPD()
    impure.pure = False
    simulate(P, TrialParams(n_trials=4, duration_s=5, seed=0), PDPilot(), impure)
    assert impure.rows_evaluated == counts["always"]
