"""The preflight's composed cell configs reach a cell group's job (vip.composed_cells): the job
composes none of them again, and a cell the handoff does not hold is still composed."""
import os

import hydra
import mlflow
import pytest
from omegaconf import OmegaConf

from vip import composed_cells


def test_key_ignores_order_and_hydras_own_overrides_and_refuses_a_repeated_key():
    a = composed_cells.key(["pilot=pd", "assistant=none", "hydra.sweep.dir=/x", "hydra/launcher=basic"])
    assert a == composed_cells.key(["assistant=none", "pilot=pd"])
    assert a != composed_cells.key(["assistant=pd", "pilot=pd"])
    assert composed_cells.key(["trial.seed=1", "trial.seed=2"]) is None


def test_a_published_cell_is_found_by_its_overrides_and_nothing_is_left(monkeypatch):
    monkeypatch.delenv(composed_cells.ENV, raising=False)
    cfg = OmegaConf.create({"pilot": {"name": "pd"}, "trial": {"seed": 3}, "hydra": {"x": 1}})
    composed_cells.keep(["pilot=pd", "trial.seed=3"], cfg)
    folder = composed_cells.publish()
    try:
        found = composed_cells.lookup(["trial.seed=3", "pilot=pd"])
        assert OmegaConf.to_container(found) == {"pilot": {"name": "pd"}, "trial": {"seed": 3}}
        assert OmegaConf.is_struct(found)
        assert composed_cells.lookup(["trial.seed=4", "pilot=pd"]) is None
    finally:
        composed_cells.discard()
    assert not os.path.exists(folder) and composed_cells.ENV not in os.environ


def test_a_group_job_composes_none_of_its_cells_again(tmp_path, monkeypatch):
    from vip import run

    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("VIP_PARENT_RUN_ID", raising=False)
    monkeypatch.delenv(composed_cells.ENV, raising=False)
    in_job = []
    real = hydra.compose

    def counting(*args, **kwargs):
        in_job.append(kwargs.get("overrides"))
        return real(*args, **kwargs)

    monkeypatch.setattr(hydra, "compose", counting)  # what vip.cells.compose_group imports
    seen = []
    publish = composed_cells.publish
    monkeypatch.setattr(composed_cells, "publish", lambda: seen.append(publish()) or seen[-1])
    monkeypatch.setattr("sys.argv", ["vip.run"])
    run.main(["-m", "hydra/launcher=basic", "pilot=pd", "assistants=[none,pd]", "trial.duration_s=1",
              "trial.n_trials=2", "tracking.log_plots=false", f"hydra.sweep.dir={tmp_path}/multirun"])
    assert in_job == []  # the job took both cells from the preflight
    assert len(seen) == 1 and seen[0] and not os.path.exists(seen[0])  # the handoff is gone after the sweep
    assert composed_cells.ENV not in os.environ
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path}/outputs/mlflow.db")
    cells = mlflow.search_runs(experiment_names=["vip"], filter_string="tags.`vip.kind` = 'cell'")
    assert sorted(cells["tags.mlflow.runName"]) == ["pd/none", "pd/pd"]
    assert set(cells["status"]) == {"FINISHED"}


def test_without_the_handoff_a_group_job_composes_its_cells(tmp_path, monkeypatch):
    from vip import run

    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("VIP_PARENT_RUN_ID", raising=False)
    monkeypatch.delenv(composed_cells.ENV, raising=False)
    monkeypatch.setattr(composed_cells, "publish", lambda: None)  # e.g. workers that cannot see the file
    in_job = []
    real = hydra.compose
    monkeypatch.setattr(hydra, "compose", lambda *a, **k: in_job.append(k.get("overrides")) or real(*a, **k))
    monkeypatch.setattr("sys.argv", ["vip.run"])
    run.main(["-m", "hydra/launcher=basic", "pilot=pd", "assistants=[none,pd]", "trial.duration_s=1",
              "trial.n_trials=2", "tracking.log_plots=false", f"hydra.sweep.dir={tmp_path}/multirun"])
    assert len(in_job) == 2
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path}/outputs/mlflow.db")
    cells = mlflow.search_runs(experiment_names=["vip"], filter_string="tags.`vip.kind` = 'cell'")
    assert set(cells["status"]) == {"FINISHED"} and len(cells) == 2
