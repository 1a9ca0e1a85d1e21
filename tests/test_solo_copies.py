"""A solo cell is the same under every pilot-response rule, so a sweep over rules simulates it once.

The engine's claim (vip.sim.coperf.RULE_FIELDS): a solo row reads none of the rule's fields, alone
or beside assisted cells. The sweep's use of it (vip.cells.run_cells): the other rules' solo runs
take the simulated one's per-trial metrics, and every cell's numbers — solo and assisted, with
their differences — equal those of a sweep that simulates every solo (one logging trial logs,
which a copy cannot have). The same holds across experiments: a cell whose resume key a FINISHED
run of another experiment holds (the sensitivity sweep's cells under the grid's rule) takes that
run's numbers."""
import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from mlflow.tracking import MlflowClient

from tests.stand_ins import AnglePredictor
from tests.sweeps import sweep
from vip import metrics
from vip.policies.analytic import PDAssistant, PDPilot
from vip.sim.coperf import RULE_FIELDS
from vip.sim.engine import CrashGate, TrialParams, simulate_cells
from vip.sim.physics import PhysicsParams

P = PhysicsParams()
BASE = TrialParams(n_trials=3, duration_s=4, seed=2)
RULES = [dict(follow="lagged", reaction_delay_s=0.1, acceptance_prob=0.5, execution_noise=0.2),
         dict(follow="onset", reaction_delay_s=0.0, reaction_delay_jitter_s=0.0),
         dict(follow="ref", ref_frame_rate_hz=20.0, pilot_noise=True, acceptance_prob=1.0),
         dict(follow="ref", ref_frame_rate_hz=60.0, execution_noise=0.0, pilot_noise=False)]


def test_every_rule_field_is_varied_here():
    assert set(RULE_FIELDS) == {k for r in RULES for k in r}


@pytest.mark.parametrize("beside_assisted", [False, True])
def test_a_solo_cells_trials_are_the_same_under_every_rule(beside_assisted):
    gate = CrashGate(predictor=AnglePredictor())  # the trigger's alarm is in the solo cell's numbers
    frames = []
    for rule in RULES:
        trial = dataclasses.replace(BASE, **rule)
        cells = [None, PDAssistant()] if beside_assisted else [None]
        log = simulate_cells(P, trial, PDPilot(), cells, gate)[0]
        frames.append(log.to_frame())
    for other in frames[1:]:
        pd.testing.assert_frame_equal(frames[0], other)
    assert metrics.per_trial(frames[0])["pct_triggered"].gt(0).any()  # the alarm did fire


def _cells(cwd: Path, experiment: str = "vip") -> pd.DataFrame:
    client = MlflowClient(f"sqlite:///{cwd}/outputs/mlflow.db")
    exp = client.get_experiment_by_name(experiment)
    runs = client.search_runs([exp.experiment_id], filter_string="tags.`vip.kind` = 'cell'")
    assert {r.info.status for r in runs} == {"FINISHED"}
    rows = []
    for r in runs:
        per_trial = client.download_artifacts(r.info.run_id, "per_trial_metrics.csv", str(cwd / r.info.run_id))
        rows.append({"run_id": r.info.run_id, "key": r.data.tags["vip.resume_key"],
                     "rule": r.data.tags["vip.rule"], "assistant": r.data.tags["vip.assistant"],
                     "copy_of": r.data.tags.get("vip.solo_copy_of"), "diffs_solo_run": r.data.tags.get("vip.diffs_solo_run"),
                     "same_cell_of": r.data.tags.get("vip.copy_of"),
                     "metrics": {k: v for k, v in r.data.metrics.items() if not k.startswith(("time_", "group_"))},
                     "per_trial": pd.read_csv(per_trial)})
    return pd.DataFrame(rows).set_index("key")


def test_a_sweep_over_rules_simulates_each_solo_once_with_the_same_numbers(tmp_path):
    args = ["-m", "pilot=pd", "assistant=none,pd", "response=lagged_0.1,onset_0.1,ref_20", "trial.duration_s=4",
            "trial.n_trials=2", "hydra.launcher.n_jobs=1", "tracking.log_plots=false"]
    copied = sweep(tmp_path / "copied", *args, "tracking.log_trials=false")
    assert copied.stdout.count("another rule's same solo cell") == 2
    sweep(tmp_path / "simulated", *args, "tracking.log_trials=true")
    a, b = _cells(tmp_path / "copied"), _cells(tmp_path / "simulated")
    assert len(a) == 6 and sorted(a.index) == sorted(b.index)  # the same cells (resume keys)
    solos = a[a["assistant"] == "none"]
    original = solos[solos["copy_of"].isna()]
    assert len(original) == 1 and set(solos["copy_of"].dropna()) == {original["run_id"].item()}
    assert b["copy_of"].isna().all()  # a cell that logs its trial log is always simulated
    for key in a.index:
        pd.testing.assert_series_equal(pd.Series(a.loc[key, "metrics"]).sort_index(),  # NaN = NaN
                                       pd.Series(b.loc[key, "metrics"]).sort_index(), check_exact=True)
        pd.testing.assert_frame_equal(a.loc[key, "per_trial"], b.loc[key, "per_trial"])
    # each rule's assisted cell takes its differences from that rule's own solo run, copy or not
    for _, helped in a[a["assistant"] == "pd"].iterrows():
        own = solos[solos["rule"] == helped["rule"]]["run_id"].item()
        assert helped["diffs_solo_run"] == own
        assert np.isfinite(helped["metrics"]["diff_crashes"])


def test_a_cell_finished_in_another_experiment_is_copied_with_its_numbers(tmp_path):
    args = ["-m", "pilot=pd", "assistant=none,pd", "trial.duration_s=4", "trial.n_trials=2",
            "hydra.launcher.n_jobs=1", "tracking.log_plots=false", "tracking.log_trials=false"]
    store = tmp_path / "store"
    first = sweep(store, *args, "tracking.experiment=first")
    assert "another experiment" not in first.stdout
    second = sweep(store, *args, "tracking.experiment=second")
    assert second.stdout.count("the same cell in another experiment") == 2
    forced = sweep(store, *args, "tracking.experiment=forced", "force=true")
    logged = sweep(store, *args[:-1], "tracking.log_trials=true", "tracking.experiment=logged")
    assert "another experiment" not in forced.stdout + logged.stdout  # forced, or logging a trial log: simulated
    a, b = _cells(store, "first"), _cells(store, "second")
    assert sorted(a.index) == sorted(b.index) and len(a) == 2  # the same cells (resume keys)
    assert a["same_cell_of"].isna().all() and (b["same_cell_of"] == a.loc[b.index, "run_id"]).all()
    for other in ("forced", "logged"):
        assert _cells(store, other)["same_cell_of"].isna().all()
    for key in a.index:
        pd.testing.assert_series_equal(pd.Series(a.loc[key, "metrics"]).sort_index(),
                                       pd.Series(b.loc[key, "metrics"]).sort_index(), check_exact=True)
        pd.testing.assert_frame_equal(a.loc[key, "per_trial"], b.loc[key, "per_trial"])
    helped = b[b["assistant"] == "pd"].iloc[0]  # its differences against its own experiment's solo run
    assert helped["diffs_solo_run"] == b[b["assistant"] == "none"]["run_id"].item()
    assert np.isfinite(helped["metrics"]["diff_crashes"])
    again = sweep(store, *args, "tracking.experiment=second")  # resuming: FINISHED here, so skipped
    assert again.stdout.count("already FINISHED") == 2
