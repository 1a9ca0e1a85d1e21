"""The disagreements a study assistant is fine-tuned on, and the targets the fit aims at.

A coaching trial (vip.play) saves, next to its trial_<i>.json, trial_<i>_disagreements.npz: per
disagreement the model's own input window (engine format (W, 4) [θ, ω, d, destab] at the model's
rate), the model's action and the person's (opposite-direction) input.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vip.finetuning.config import check_target
from vip.play import store


@dataclass(frozen=True)
class CoachingSamples:
    """Every disagreement of one assistant's coaching trials, in the order of the trial files."""

    window: np.ndarray        # (N, W, 4) [θ (rad), ω (rad/s), d, destab] at the model's rate
    model_action: np.ndarray  # (N,) the model's deflection in [-1, 1]
    human_action: np.ndarray  # (N,) the person's input in [-1, 1]
    participant: np.ndarray   # (N,) who coached each sample
    trials: int               # coaching trials found, with or without disagreements

    def __len__(self) -> int:
        return len(self.model_action)

    @property
    def people(self) -> list[str]:
        return sorted(set(self.participant.tolist()))


def coaching_samples(data_dir: str | Path, key: str) -> CoachingSamples:
    """All finished coaching trials of assistant `key` under `data_dir` (any participant) with
    the original version; a folder without any is an error (session 1 has not run)."""
    windows, model, human, who = [], [], [], []
    trials = 0
    for meta_path in sorted(Path(data_dir).rglob("trial_*.json")):
        meta = store.read_json(meta_path)
        if meta.get("mode") != "coaching" or meta.get("assistant_key") != key:
            continue
        if meta.get("assistant_version", "original") != "original":
            continue
        trials += 1
        npz = meta_path.with_name(meta_path.stem + "_disagreements.npz")
        if not npz.exists():
            continue
        z = np.load(npz)
        if len(z["model_action"]):
            windows.append(z["window"])
            model.append(z["model_action"])
            human.append(z["human_action"])
            who += [meta.get("participant")] * len(z["model_action"])
    if trials == 0:
        raise ValueError(f"no coaching trials of assistant {key!r} under {data_dir}: run session 1 first "
                         f"(python -m vip.play +study=... session=1 participant=...)")
    if not model:
        return CoachingSamples(np.zeros((0, 1, 4)), np.zeros(0), np.zeros(0), np.array([], dtype=object), trials)
    shapes = {w.shape[1:] for w in windows}
    if len(shapes) != 1:
        raise ValueError(f"coaching windows of assistant {key!r} differ in shape: {sorted(shapes)}")
    return CoachingSamples(np.concatenate(windows), np.concatenate(model), np.concatenate(human),
                           np.array(who, dtype=object), trials)


def targets(samples: CoachingSamples, rule: str) -> np.ndarray:
    """model_flipped: −model_action (the person's direction, the model's magnitude); human: the input."""
    check_target(rule)
    if rule == "model_flipped":
        return np.clip(-np.asarray(samples.model_action, float), -1.0, 1.0)
    return np.clip(np.asarray(samples.human_action, float), -1.0, 1.0)
