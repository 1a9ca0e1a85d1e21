"""Assisted-minus-solo differences, logged onto each assisted cell run (the paper's Table 3).

Every cell run carries `vip.baseline_key` = hash(physics, trial, pilot): the cells that share it
fly the same pilot on the same paired trials, and the one with `assistant=none` is their solo
baseline. An assisted cell whose solo baseline is FINISHED when the cell is logged (simulated in
the same cell group, or by an earlier job) gets its differences in the same write as its own
metrics (vip.cells); the others are filled in after the job's cells are logged
(`fill_differences`), so whichever of a baseline and its assisted cells finishes last completes
them, and the sweep's end fills any gap; MLflow's compare view shows Table-3 numbers directly:
`diff_<metric>` (assisted − solo of the cell aggregates: crashes summed over trials, the rest
averaged) and `diff_p_<metric>` (paired two-tailed t-test over trials).
"""
from __future__ import annotations

import tempfile
import time
from pathlib import Path
from urllib.parse import urlparse
from urllib.request import url2pathname

import pandas as pd
from mlflow.entities import Metric, RunTag
from mlflow.exceptions import MlflowException
from mlflow.tracking import MlflowClient

from vip import metrics
from vip.mlflow_names import Artifact, Tag, where

SOLO = "none"  # the assistant of a solo baseline cell


def read_per_trial(client: MlflowClient, run_id: str, artifact_uri: str | None = None) -> pd.DataFrame:
    """A cell run's per-trial metrics. Given the run's `artifact_uri` (from the search that found
    it) and a local store, the file is read where it lies: a download costs ~50 ms of store
    queries per run, most of a report's reading of ~700 runs."""
    if artifact_uri and artifact_uri.startswith("file://"):
        path = Path(url2pathname(urlparse(artifact_uri).path)) / Artifact.PER_TRIAL
        if path.is_file():
            return pd.read_csv(path, index_col="trial")
    with tempfile.TemporaryDirectory() as tmp:
        path = client.download_artifacts(run_id, Artifact.PER_TRIAL, tmp)
        return pd.read_csv(path, index_col="trial")


def difference_metrics(assisted: pd.DataFrame, solo: pd.DataFrame, assisted_agg: dict | None = None,
                       solo_agg: dict | None = None) -> dict[str, float]:
    """diff_<m> and diff_p_<m> for every metric column shared by the two per-trial frames
    (`*_agg`: their `metrics.aggregate`, when the caller has them already)."""
    agg_a = metrics.aggregate(assisted) if assisted_agg is None else assisted_agg
    agg_s = metrics.aggregate(solo) if solo_agg is None else solo_agg
    solo = solo.loc[assisted.index]
    shared = [c for c in assisted.columns if c in solo.columns]
    # only the t-test: the report computes the rest (Wilcoxon, bootstrap) once, for every cell
    ps = metrics.paired_t_ps(assisted[shared].to_numpy(float), solo[shared].to_numpy(float))
    out = {}
    for m, p in zip(shared, ps):
        out[f"diff_{m}"] = float(agg_a[m] - agg_s[m])
        out[f"diff_p_{m}"] = float(p)
    return out


def _newest_finished(experiment_id: str, where_tags: str):
    """(the newest FINISHED run matching the tag clause, its client), or (None, client)."""
    client = MlflowClient()
    runs = client.search_runs([experiment_id], filter_string=f"{where_tags} and attributes.status = 'FINISHED'",
                              order_by=["attributes.start_time DESC"], max_results=1)
    return (runs[0] if runs else None), client


def finished_solo(experiment_id: str, baseline_key: str) -> tuple[str, pd.DataFrame] | None:
    """(run id, per-trial metrics) of the newest FINISHED solo run of a baseline, or None: what
    `fill_differences` computes against, for a job that logs assisted cells of it."""
    run, client = _newest_finished(experiment_id, f"{where(Tag.BASELINE_KEY, baseline_key)} and "
                                                  f"{where(Tag.ASSISTANT, SOLO)}")
    if run is None:
        return None
    return run.info.run_id, read_per_trial(client, run.info.run_id, run.info.artifact_uri)


def solo_to_copy(experiment_id: str, solo_key: str) -> tuple[str, pd.DataFrame] | None:
    """(run id, per-trial metrics) of the newest FINISHED solo run with this rule-free key
    (vip.cells.solo_key) — another pilot-response rule's solo cell of the same pilot and trials,
    whose numbers are this one's — or None. A copy names the run it copied, so that run's id."""
    run, client = _newest_finished(experiment_id, where(Tag.SOLO_KEY, solo_key))
    if run is None:
        return None
    return copied_numbers(client, run)


def copied_numbers(client: MlflowClient, run) -> tuple[str, pd.DataFrame]:
    """(the run that simulated these numbers, per-trial metrics) of a FINISHED cell run a copy
    takes them from: the run itself, or the one it copied in turn."""
    origin = run.data.tags.get(Tag.COPY_OF) or run.data.tags.get(Tag.SOLO_COPY_OF) or run.info.run_id
    return origin, read_per_trial(client, run.info.run_id, run.info.artifact_uri)


def fill_differences(experiment_id: str, baseline_key: str) -> int:
    """Log differences onto every FINISHED assisted run of this baseline that lacks them.

    Returns the number of runs updated (0 when the solo baseline is not FINISHED yet)."""
    client = MlflowClient()
    runs = client.search_runs(
        [experiment_id],
        filter_string=f"{where(Tag.BASELINE_KEY, baseline_key)} and attributes.status = 'FINISHED'",
        order_by=["attributes.start_time DESC"], max_results=10000)
    solo = next((r for r in runs if r.data.tags.get(Tag.ASSISTANT) == SOLO), None)
    if solo is None:
        return 0
    solo_id = solo.info.run_id
    todo = [r for r in runs if r.data.tags.get(Tag.ASSISTANT) != SOLO
            and r.data.tags.get(Tag.DIFFS_SOLO_RUN) != solo_id]
    if not todo:
        return 0
    solo_trials = read_per_trial(client, solo_id, solo.info.artifact_uri)
    solo_agg = metrics.aggregate(solo_trials)  # once for every run it is compared with
    now = int(time.time() * 1000)
    updated = 0
    for r in todo:
        diffs = difference_metrics(read_per_trial(client, r.info.run_id, r.info.artifact_uri), solo_trials,
                                   solo_agg=solo_agg)
        try:  # metrics and the tag in one batch (one transaction in the sqlite store)
            client.log_batch(r.info.run_id, metrics=[Metric(k, v, now, 0) for k, v in diffs.items()],
                             tags=[RunTag(Tag.DIFFS_SOLO_RUN, solo_id)])
        except MlflowException:
            # two jobs finishing at once (e.g. the two cell groups of a grid) may fill the same
            # run concurrently; the one that lost the race leaves the other's (equal) values
            if client.get_run(r.info.run_id).data.tags.get(Tag.DIFFS_SOLO_RUN) != solo_id:
                raise
            continue
        updated += 1
    return updated
