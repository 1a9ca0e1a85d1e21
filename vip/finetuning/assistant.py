"""Fine-tuning one study assistant between the sessions, the whole step: check the config, read
the coaching samples, fit, fly the original and the fine-tuned assistant solo, register, and log
it all to one MLflow run in the study's experiment.

`finetune(cfg)` takes the keys of conf/finetune.yaml: `study`, `assistant_key`, `data_dir`,
`physics`, `tracking` and the settings of conf/finetuning/default.yaml (`python -m vip.finetune`
composes them; vip.hitl_sim builds them from its `finetune` section).
"""
from __future__ import annotations

import math
import time
from typing import Mapping

import mlflow

from vip import solo_flights, tracking
from vip.config import build_policy, physics_params
from vip.finetuning.config import check
from vip.finetuning.fits import FITS
from vip.finetuning.registration import mark_finetuned, pin_original
from vip.finetuning.samples import coaching_samples, targets
from vip.mlflow_names import Tag
from vip.models.threads import one_torch_thread
from vip.study_models import ALIAS, original_policy_config, registered_name

SOLO_METRICS = ("crashes", "mean_abs_theta_deg", "pct_destab")


def solo_performance(policy, physics, evaluate: Mapping) -> dict[str, float]:
    """The assistant flying alone in the engine: crashes (summed over trials), mean |θ| (deg), % destab."""
    flown = solo_flights.fly(policy, physics, n_trials=int(evaluate["n_trials"]),
                             duration_s=float(evaluate["duration_s"]), seed=int(evaluate["seed"]))
    return {k: flown[k] for k in SOLO_METRICS}


def summary(key: str, out: Mapping) -> str:
    return (f"[vip.finetune] {key} ({out['kind']}): {out['samples']:.0f} samples from {out['people']:.0f} people -> "
            f"{out['registered_name']} v{out['version']} @{out['alias']}; "
            f"solo crashes {out['solo_before_crashes']:.0f} -> {out['solo_after_crashes']:.0f}")


def finetune(cfg: Mapping) -> dict:
    """Fine-tune study assistant `assistant_key` on the coaching samples under `data_dir` and
    register it with alias `hitl`; returns the run's figures and the registered version."""
    key, entry, kind = check(cfg)
    one_torch_thread()
    t0 = time.perf_counter()
    samples = coaching_samples(cfg["data_dir"], key)
    t = targets(samples, str(cfg["target"]))
    physics = physics_params(cfg["physics"])
    exp_id = tracking.prepare_store(cfg["tracking"])
    name = registered_name(entry)
    label = entry.get("label", key)
    before = build_policy(original_policy_config(entry), "assistant")
    mlflow.end_run()
    with mlflow.start_run(experiment_id=exp_id, run_name=f"finetune {key} ({label})",
                          tags={Tag.KIND: "finetune", Tag.STUDY: str(cfg["study"]["name"]), Tag.ASSISTANT: key,
                                Tag.ASSISTANT_KIND: kind, Tag.REGISTERED_NAME: name,
                                Tag.GIT_COMMIT: tracking.git_commit()}):
        people = samples.people
        mlflow.log_params({"assistant": key, "label": label, "kind": kind, "data_dir": str(cfg["data_dir"]),
                           "target": cfg["target"], "participants": ",".join(people)[:6000]})
        fit = FITS[kind](entry, before, samples, t, cfg)
        solo_before = solo_performance(before, physics, cfg["evaluate"])
        solo_after = solo_performance(fit.policy, physics, cfg["evaluate"])
        pin_original(entry)
        mv = fit.register(name)
        mark_finetuned(name, str(mv.version), finetuned_from=str(entry["policy"].get("model", "pd")), samples=len(t))
        out = {"samples": float(len(t)), "people": float(len(people)), "trials": float(samples.trials),
               **{k: float(v) for k, v in fit.figures.items()},
               **{f"solo_before_{k}": v for k, v in solo_before.items()},
               **{f"solo_after_{k}": v for k, v in solo_after.items()},
               "time_s": time.perf_counter() - t0}
        mlflow.log_metrics({k: v for k, v in out.items() if math.isfinite(v)})
    out.update({"registered_name": name, "version": str(mv.version), "alias": ALIAS, "kind": kind})
    print(summary(key, out))
    return out
