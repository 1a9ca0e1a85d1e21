"""One MLflow run per finished study task (`play.mlflow: true`): params, metrics, trial files.

The run is tagged `vip.kind=human_task` with participant, session, task and assistant, so the
report can find a study's tasks in the store; the task folder (per-step logs, cues, disagreement
samples, metadata) is logged as artifacts.
"""
from __future__ import annotations

from typing import Mapping

from vip.mlflow_names import Tag
from vip.play import store


def task_logger(cfg: Mapping):
    # lazy: mlflow and scipy (~3 s), only for sessions that log tasks (play.mlflow); vip.play --help
    # imports this module
    import mlflow

    from vip import metrics, tracking

    exp_id = tracking.prepare_store(cfg["tracking"])

    def log(info: dict) -> None:
        frame, metas = store.load_task(info["folder"])
        agg = metrics.aggregate(metrics.per_trial(frame)) if len(frame) else {}
        tags = {Tag.KIND: "human_task", Tag.STUDY: str(cfg["study"].get("name")),
                Tag.PARTICIPANT: info["participant"], Tag.SESSION: str(info["session"]),
                Tag.TASK: info["task"], Tag.ASSISTANT: str(info["assistant_key"]),
                Tag.ASSISTANT_VERSION: info["assistant_version"], Tag.GIT_COMMIT: tracking.git_commit()}
        mlflow.end_run()
        with mlflow.start_run(experiment_id=exp_id, run_name=f"{info['participant']}/s{info['session']}/{info['task']}",
                              tags=tags):
            mlflow.log_params({"participant": info["participant"], "session": info["session"], "task": info["task"],
                               "n_trials": len(metas)})
            mlflow.log_metrics({k: float(v) for k, v in agg.items() if v == v})
            mlflow.log_artifacts(info["folder"], artifact_path="task")

    return log
