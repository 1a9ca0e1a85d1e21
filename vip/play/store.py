"""Files of the human-subject study, one folder per participant, session and task:

    <out_dir>/<participant>/participant.json                 assignment, label, group (simulated)
    <out_dir>/<participant>/session<k>/state.json            progress: tasks done, interruptions
    <out_dir>/<participant>/session<k>/<task>/trial_<i>.parquet        per-step log (vip.sim.log.COLUMNS)
    <out_dir>/<participant>/session<k>/<task>/trial_<i>_cues.parquet   per step: arrow shown, catch flag
    <out_dir>/<participant>/session<k>/<task>/trial_<i>_disagreements.npz   coaching only
    <out_dir>/<participant>/session<k>/<task>/trial_<i>.json           metadata, written last
    <out_dir>/<participant>/survey.json                      after session 2

A trial counts as done only when its JSON exists (it is written after the data files, by rename),
so an interruption never leaves a half-written trial that a resume would skip.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pandas as pd

from vip.sim.log import COLUMNS


def session_dir(out_dir, participant: str, session: int) -> Path:
    return Path(out_dir) / participant / f"session{int(session)}"


def task_dir(out_dir, participant: str, session: int, task: str) -> Path:
    return session_dir(out_dir, participant, session) / task


def write_json(path: Path, obj) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(obj, indent=2, default=_jsonable))
    os.replace(tmp, path)


def read_json(path: Path, default=None):
    path = Path(path)
    return json.loads(path.read_text()) if path.exists() else default


def _jsonable(x):
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.floating,)):
        return float(x)
    if isinstance(x, np.ndarray):
        return x.tolist()
    return str(x)


def trial_done(folder: Path, i: int) -> bool:
    return (Path(folder) / f"trial_{i}.json").exists()


def save_trial(folder: Path, i: int, result, extra_meta: dict) -> Path:
    """Write one trial's files; returns the parquet path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    frame = result.log.to_frame()
    assert tuple(frame.columns) == COLUMNS
    path = folder / f"trial_{i}.parquet"
    frame.to_parquet(path, compression="zstd", index=False)
    result.cues.to_parquet(folder / f"trial_{i}_cues.parquet", compression="zstd", index=False)
    if result.meta.get("mode") == "coaching":
        np.savez_compressed(folder / f"trial_{i}_disagreements.npz", **result.disagreements)
    write_json(folder / f"trial_{i}.json", {**result.meta, **extra_meta})
    return path


def load_task(folder: Path) -> tuple[pd.DataFrame, list[dict]]:
    """All finished trials of a task folder: concatenated per-step frame and their metadata."""
    folder = Path(folder)
    frames, metas = [], []
    for meta_path in sorted(folder.glob("trial_*.json"), key=lambda p: int(p.stem.split("_")[1])):
        i = int(meta_path.stem.split("_")[1])
        f = pd.read_parquet(folder / f"trial_{i}.parquet")
        f["trial"] = i
        cues = folder / f"trial_{i}_cues.parquet"
        if cues.exists():
            c = pd.read_parquet(cues)
            f["arrow"] = c["arrow"].to_numpy()
            f["catch"] = c["catch"].to_numpy()
        frames.append(f)
        metas.append(read_json(meta_path))
    frame = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=list(COLUMNS))
    return frame, metas
