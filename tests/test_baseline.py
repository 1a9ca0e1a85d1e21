"""Assisted-minus-solo differences: filled once per run, also when two jobs fill at the same time."""
import numpy as np
import pandas as pd
import pytest
from mlflow.exceptions import MlflowException
from mlflow.tracking import MlflowClient

from vip import tracking
from vip.baseline import fill_differences
from vip.metrics import METRICS
from vip.mlflow_names import Artifact


def _cell(client, exp_id, tmp_path, assistant, shift):
    run = client.create_run(exp_id, tags={"vip.kind": "cell", "vip.baseline_key": "b", "vip.assistant": assistant})
    rng = np.random.default_rng(len(assistant))
    frame = pd.DataFrame(rng.normal(size=(4, len(METRICS))) + shift, columns=list(METRICS),
                         index=pd.Index(range(4), name="trial"))
    folder = tmp_path / run.info.run_id
    folder.mkdir()
    frame.to_csv(folder / Artifact.PER_TRIAL)
    client.log_artifacts(run.info.run_id, str(folder))
    client.set_terminated(run.info.run_id, "FINISHED")
    return run.info.run_id


@pytest.fixture
def store(tmp_path):
    exp_id = tracking.prepare_store({"uri": f"sqlite:///{tmp_path}/mlflow.db",
                                     "artifact_root": str(tmp_path / "artifacts"), "experiment": "vip"})
    client = MlflowClient()
    solo = _cell(client, exp_id, tmp_path, "none", 0.0)
    helped = _cell(client, exp_id, tmp_path, "pd", 1.0)
    return client, exp_id, solo, helped


def test_differences_are_filled_once(store):
    client, exp_id, solo, helped = store
    assert fill_differences(exp_id, "b") == 1
    run = client.get_run(helped)
    assert run.data.tags["vip.diffs_solo_run"] == solo and "diff_crashes" in run.data.metrics
    assert fill_differences(exp_id, "b") == 0


def test_a_concurrent_fill_of_the_same_run_is_not_an_error(store, monkeypatch):
    client, exp_id, solo, helped = store
    real = MlflowClient.log_batch

    def other_job_was_first(self, run_id, *args, **kwargs):
        real(self, run_id, *args, **kwargs)  # the other job's identical batch lands first ...
        raise MlflowException("UNIQUE constraint failed: tags.key, tags.run_uuid")  # ... ours collides

    monkeypatch.setattr(MlflowClient, "log_batch", other_job_was_first)
    assert fill_differences(exp_id, "b") == 0
    assert client.get_run(helped).data.tags["vip.diffs_solo_run"] == solo


def test_any_other_store_error_is_raised(store, monkeypatch):
    client, exp_id, _, _ = store

    def broken(self, *args, **kwargs):
        raise MlflowException("database is locked")

    monkeypatch.setattr(MlflowClient, "log_batch", broken)
    with pytest.raises(MlflowException, match="locked"):
        fill_differences(exp_id, "b")
