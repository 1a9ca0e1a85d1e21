"""Train one deep-learning twin / assistant and register it: `python -m vip.train model=dl/<arch> ...`.

    python -m vip.train model=dl/lstm model.subset=good model.window_s=0.2
    python -m vip.train model=dl/gru model.subset=med model.window_s=0.3 model.future_s=0.1
    python -m vip.train model=dl/mlp model.subset=bad model.window_s=0.5 profile=paper
    python -m vip.train -m experiment=dl_zoo            # the 40 MARS models (joblib, 2 workers)

What happens (why in brackets):

1. The human data of `model.source` (`data.mars` / `data.vip` paths) is loaded once per process
   and cut into windows at its own rate (`vip.training.dl_dataset`: segments never cross a
   crash; trials split into train / validation / test — validation is not the test set).
2. Normalisation statistics from the training windows go into the module (the policy then needs
   nothing but the module to act). By default the network predicts the change from the newest
   deflection (`model.residual`, see vip.models.dl_common); `model.residual=false` is the
   study's direct output.
3. Adam on the Huber loss (δ = 1) of normalised targets, as in the study. Each epoch draws
   `samples_per_epoch` training windows with the seeded generator [the study's full passes over
   millions of windows do not fit a 2-core budget; the profile sets the sample budget]. Early
   stopping on validation MAE (min_delta, patience); the best epoch's weights are kept.
4. Test MAE / RMSE (deflection units) on held-out trials are logged; the module is logged as
   architecture + weights (`vip.registry.log_torch`, no pickle) and registered as
   `registered_name(model)`, e.g.
   `vip-dl-lstm-good-w0.2-mars`, `vip-dl-gru-med-w0.3f0.1-mars`, `vip-dl-mlp-good_med_bad-w0-mars`;
   the version is tagged (architecture, window, data, seed, profile, test errors, train command)
   and described, then gets the alias `<profile>` (configs name it `models:/<name>@quick`).

Everything random (weight init, dropout, epoch draws) is seeded from the run's `seed`.
"""
from __future__ import annotations

import math
import os
import sys
import time
from functools import lru_cache
from pathlib import Path

import numpy as np

from vip import registry
from vip.config import ConfigError, to_container
from vip.data import loaders
from vip.data.loaders import DataError
from vip.mlflow_names import Tag
from vip.models.dl_common import HEADS
from vip.models.recurrent import build
from vip.models.threads import one_torch_thread
from vip.models.zoo import (ARCHS, SOURCES, command_for, fmt_seconds, parse_registered_name,  # noqa: F401
                            registered_name, train_command)
from vip.training import dl_dataset as dd
from vip.training.dl_dataset import SUBSETS

BUDGET_KEYS = ("samples_per_epoch", "max_epochs", "patience", "batch_size", "eval_samples", "test_samples")


def validate(cfg) -> None:
    """Checks of the model section (run by vip.train before any store or run is touched)."""
    c = to_container(cfg)
    m = c["model"]

    def need(cond: bool, key: str, expected: str) -> None:
        if not cond:
            raise ConfigError(f"model.{key}={m.get(key)!r} is invalid: expected {expected}")

    need(m.get("arch") in ARCHS, "arch", f"one of {', '.join(ARCHS)}")
    need(m.get("subset") in SUBSETS, "subset", f"one of {', '.join(SUBSETS)}")
    need(m.get("source") in SOURCES, "source", f"one of {', '.join(SOURCES)}")
    need(m.get("head") in HEADS, "head", f"one of {', '.join(HEADS)}")
    nc = m.get("n_components")
    need(isinstance(nc, int) and not isinstance(nc, bool) and 1 <= nc <= 50, "n_components", "a whole number in [1, 50]")
    for key in ("window_s", "future_s"):
        v = m.get(key)
        need(isinstance(v, (int, float)) and not isinstance(v, bool) and 0 <= v <= 5, key, "seconds in [0, 5]")
    need(isinstance(m.get("variant"), str) and all(ch.isalnum() or ch == "_" for ch in m["variant"]),
         "variant", "letters, digits or _ (a name suffix)")
    need(isinstance(m.get("lr"), (int, float)) and m["lr"] > 0, "lr", "a learning rate > 0")
    sr = m.get("sample_rate_hz")
    need(sr is None or (isinstance(sr, (int, float)) and not isinstance(sr, bool) and sr > 0), "sample_rate_hz",
         "null (the data's own rate) or a rate in Hz that divides it")
    init = m.get("init_from")
    need(init is None or (isinstance(init, str) and init.startswith("models:/")), "init_from",
         "null or a registered model URI models:/<name>/<version>")
    ppg = m.get("people_per_group")
    need(ppg is None or (isinstance(ppg, int) and ppg >= 1), "people_per_group", "null or an integer ≥ 1")
    budgets = m.get("budget", {})
    profile = c.get("profile")
    if not isinstance(budgets, dict) or profile not in budgets:
        raise ConfigError(f"model.budget.{profile} is missing: expected a budget per profile (quick, paper)")
    for key in BUDGET_KEYS:
        v = budgets[profile].get(key)
        if not (isinstance(v, int) and not isinstance(v, bool) and v >= (0 if key == "patience" else 1)):
            raise ConfigError(f"model.budget.{profile}.{key}={v!r} is invalid: expected a whole number ≥ 1")
    mt = budgets[profile].get("max_trials_per_person")
    if mt is not None and not (isinstance(mt, int) and mt >= 3):
        raise ConfigError(f"model.budget.{profile}.max_trials_per_person={mt!r} is invalid: "
                          "expected null or a whole number ≥ 3 (train, validation and test trials)")
    src = (c.get("data") or {}).get(m.get("source"))
    if not isinstance(src, dict) or "path" not in src:
        raise ConfigError(f"data.{m.get('source')}.path is missing: expected the {m.get('source')} data file")


@lru_cache(maxsize=2)
def _load(path: str, proficiency_path: str | None, fmt: str | None, mtime: float):
    return loaders.load(path, fmt=fmt, proficiency_path=proficiency_path)


def load_source(data_cfg: dict, source: str):
    """The tidy frame of `source` (cached per process: a sweep's jobs share one worker)."""
    s = data_cfg[source]
    path = Path(str(s["path"]))
    if not path.exists():
        raise DataError(path, None, None,
                        "file not found; generate the synthetic data with: python -m vip.data.generate")
    prof = s.get("proficiency_path") or s.get("proficiency")
    return _load(str(path), str(prof) if prof else None, "vip" if source == "vip" else None, path.stat().st_mtime)


def _predict(module, w, idx, batch: int = 4096) -> np.ndarray:
    import torch

    out = []
    with torch.no_grad():
        for i in range(0, len(idx), batch):
            x = torch.from_numpy(w.windows(idx[i:i + batch]))
            out.append(module(x).numpy())
    return np.concatenate(out) if out else np.zeros(0, np.float32)


def _errors(module, w, idx) -> tuple[float, float]:
    """MAE and RMSE in deflection units (predictions clipped to [−1, 1] like the engine does)."""
    if len(idx) == 0:
        return float("nan"), float("nan")
    err = np.clip(_predict(module, w, idx), -1, 1) - w.targets[idx]
    return float(np.mean(np.abs(err))), float(np.sqrt(np.mean(err ** 2)))


def _nll(module, w, idx, batch: int = 4096) -> float:
    """Mean training loss of `module` (for a mixture head: its negative log-likelihood)."""
    import torch

    total = 0.0
    with torch.no_grad():
        for i in range(0, len(idx), batch):
            b = idx[i:i + batch]
            total += float(module.loss(torch.from_numpy(w.windows(b)), torch.from_numpy(w.targets[b]))) * len(b)
    return total / max(len(idx), 1)


def fit(module, splits: dict, budget: dict, lr: float, seed: int, min_delta: float = 1e-4,
        log_metric=None, progress: bool = True, label: str = "") -> dict:
    """Adam on the module's loss, early stopping on validation (MAE for a point head, the
    negative log-likelihood for a mixture head: its mean is not what a sampling twin is judged
    by); restores the best epoch."""
    import torch
    from tqdm import tqdm

    rng = np.random.default_rng(np.random.SeedSequence(entropy=int(seed), spawn_key=(1,)))
    train, val = splits["train"], splits["validation"]
    if len(train) == 0 or len(val) == 0:
        raise ValueError(f"empty split (train {len(train)}, validation {len(val)} windows): more trials are needed")
    val_idx = np.sort(rng.choice(len(val), min(len(val), budget["eval_samples"]), replace=False))
    opt = torch.optim.Adam(module.parameters(), lr=lr)
    mixture = getattr(module, "head", "point") == "mixture"
    best = {"val_mae": math.inf, "val_score": math.inf, "epoch": -1, "state": None}
    bs = budget["batch_size"]
    n_epoch = min(len(train), budget["samples_per_epoch"])
    bar = tqdm(range(budget["max_epochs"]), desc=label or "train", unit="epoch", disable=not progress,
               file=sys.stderr, mininterval=2.0)
    epochs_run = 0
    for epoch in bar:
        module.train()
        draw = rng.choice(len(train), n_epoch, replace=False)
        total, count = 0.0, 0
        for i in range(0, n_epoch, bs):
            b = draw[i:i + bs]
            x = torch.from_numpy(train.windows(b))
            opt.zero_grad()
            loss = module.loss(x, torch.from_numpy(train.targets[b]))
            loss.backward()
            opt.step()
            total += loss.item() * len(b)
            count += len(b)
        module.eval()
        val_mae, val_rmse = _errors(module, val, val_idx)
        val_score = _nll(module, val, val_idx) if mixture else val_mae
        epochs_run = epoch + 1
        if log_metric:
            log_metric("train_nll" if mixture else "train_huber", total / max(count, 1), epoch)
            log_metric("val_mae", val_mae, epoch)
            log_metric("val_rmse", val_rmse, epoch)
            if mixture:
                log_metric("val_nll", val_score, epoch)
        bar.set_postfix(loss=f"{total / max(count, 1):.4f}", val_mae=f"{val_mae:.4f}")
        if val_score < best["val_score"] - min_delta:
            best = {"val_mae": val_mae, "val_score": val_score, "epoch": epoch,
                    "state": {k: v.detach().clone() for k, v in module.state_dict().items()}}
        elif epoch - best["epoch"] >= budget["patience"]:
            break
    if best["state"] is not None:
        module.load_state_dict(best["state"])
    module.eval()
    return {"best_epoch": best["epoch"], "epochs_run": epochs_run, "val_mae": best["val_mae"]}


def registered_name_for(c: dict) -> str:
    """The registry name a config's model gets (vip.train names the training run after it)."""
    m = c["model"]
    return registered_name(m["arch"], m["subset"], m["window_s"], m["future_s"], m["source"], m["variant"])


def version_description(m: dict, described: dict, seed: int, profile: str, test_mae: float, test_rmse: float,
                        cmd: str) -> str:
    """One paragraph on what a registered zoo version is (the registry's version page shows it)."""
    window = f"{fmt_seconds(described['window_s'])}-s window" if float(described["window_s"]) > 0 else "current sample only"
    ahead = f", predicting {fmt_seconds(described['future_s'])} s ahead" if float(described["future_s"]) > 0 else ""
    return (f"{str(m['arch']).upper()} network on {str(m['source']).upper()} "
            f"{'+'.join(SUBSETS.get(m['subset'], (m['subset'],)))} human data ({window}{ahead}, "
            f"{float(described['sample_rate_hz']):g} Hz, {described['head']} head): predicts the deflection a person of "
            f"that data makes next; a digital twin or a DL assistant. Test MAE {test_mae:.4f}, RMSE {test_rmse:.4f} "
            f"(held-out trials). Profile {profile}, seed {seed}. Train: {cmd}")


LAYER_KEYS = {"mlp": ("hidden",)}  # every other architecture is recurrent
RECURRENT_LAYER_KEYS = ("hidden_size", "num_layers", "fc", "dropout")


def build_module(m: dict, rate_hz: float):
    """A fresh network as the model config describes it (every size and default is in conf/model/dl/)."""
    layers = {k: m[k] for k in LAYER_KEYS.get(m["arch"], RECURRENT_LAYER_KEYS)}
    return build(m["arch"], **layers, activation=str(m["activation"]), sample_rate_hz=rate_hz,
                 window_s=float(m["window_s"]), future_s=float(m["future_s"]), subset=m["subset"],
                 source=m["source"], residual=bool(m["residual"]), head=str(m["head"]),
                 n_components=int(m["n_components"]))


def warm_start(fresh, uri: str):
    """A copy of the registered model `uri` to continue training from, checked against the fresh
    module the config asks for (architecture, rate, window, horizon, head must match). It keeps
    the normalisation it was trained with: its weights only make sense in those units. Why: a
    VIP twin learns from 3 people (≈ 18 min of data); from scratch it overfits within an epoch,
    started from the selected MARS twin it only has to adapt."""
    import copy

    base = registry.load_torch(uri)
    a, b = fresh.describe(), base.describe()
    for key in ("arch", "sample_rate_hz", "window_s", "future_s", "n_steps", "residual", "head", "n_components"):
        if a.get(key) != b.get(key):
            raise ValueError(f"model.init_from={uri}: its {key} is {b.get(key)!r}, the config asks for {a.get(key)!r}")
    if sum(p.numel() for p in base.parameters()) != sum(p.numel() for p in fresh.parameters()):
        raise ValueError(f"model.init_from={uri}: its layer sizes differ from the config's")
    module = copy.deepcopy(base)
    module.subset, module.source = fresh.subset, fresh.source
    return module


def trainer(cfg) -> dict:
    """vip.train entry: data → windows → fit → test → log + register. Returns the test metrics."""
    import mlflow
    import torch

    one_torch_thread()
    c = to_container(cfg)
    m, seed, profile = c["model"], int(c["seed"]), c["profile"]
    budget = m["budget"][profile]
    name = registered_name_for(c)
    cmd = train_command(m["arch"], m["subset"], m["window_s"], m["future_s"], m["source"], m["variant"])
    t0 = time.perf_counter()
    frame = load_source(c["data"], m["source"])
    spec = dd.DatasetSpec(window_s=float(m["window_s"]), future_s=float(m["future_s"]), subset=m["subset"],
                          people_per_group=m["people_per_group"],
                          max_trials_per_person=budget.get("max_trials_per_person"),
                          validation_fraction=float(m["validation_fraction"]),
                          test_fraction=float(m["test_fraction"]), pad=str(m["pad"]),
                          sample_rate_hz=m["sample_rate_hz"])
    rate = float(c["data"][m["source"]].get("rate_hz") or 0) or None
    splits, rate = dd.make_splits(frame, spec, seed=int(m["split_seed"]), sample_rate_hz=rate)
    t_data = time.perf_counter() - t0

    torch.manual_seed(seed)
    module = build_module(m, rate)
    if m["init_from"]:
        module = warm_start(module, str(m["init_from"]))
    else:
        module.fit_normalization(*dd.input_statistics(splits["train"], seed=seed, residual=module.residual))
    mlflow.set_tags({Tag.REGISTERED_NAME: name, Tag.TRAIN_COMMAND: cmd})
    mlflow.log_params({"n_train_windows": len(splits["train"]), "n_validation_windows": len(splits["validation"]),
                       "n_test_windows": len(splits["test"]), "n_steps": module.n_steps,
                       "n_future": splits["train"].n_future, "sample_rate_hz": rate})
    t1 = time.perf_counter()
    result = fit(module, splits, budget, float(m["lr"]), seed, float(m["min_delta"]),
                 log_metric=lambda k, v, s: mlflow.log_metric(k, v, step=s),
                 progress=bool(m["progress"]), label=name)
    t_fit = time.perf_counter() - t1

    rng = np.random.default_rng(np.random.SeedSequence(entropy=seed, spawn_key=(2,)))
    test = splits["test"]
    test_idx = np.sort(rng.choice(len(test), min(len(test), budget["test_samples"]), replace=False))
    test_mae, test_rmse = _errors(module, test, test_idx)
    # a baseline every regressor must beat: "repeat the deflection of the newest sample"
    hold = np.clip(test.view[test.anchors[test_idx], -1, 2], -1, 1) - test.targets[test_idx]
    metrics = {"test_mae": test_mae, "test_rmse": test_rmse, "test_mae_hold_last": float(np.mean(np.abs(hold))),
               "best_val_mae": result["val_mae"], "best_epoch": result["best_epoch"],
               "epochs_run": result["epochs_run"], "time_data_s": t_data, "time_fit_s": t_fit}
    mlflow.log_metrics(metrics)
    mv = registry.log_torch(module, name)
    described = module.describe()
    registry.describe_version(
        name, mv.version, {**described, "seed": seed, "profile": profile, "test_mae": f"{test_mae:.5f}",
                           "test_rmse": f"{test_rmse:.5f}", "train_command": cmd},
        version_description(m, described, seed, profile, test_mae, test_rmse, cmd),
        model_description=f"DL zoo network ({m['arch']}, {m['source']} {m['subset']} data); trained by: {cmd}")
    registry.set_alias(name, profile, mv.version)
    print(f"[vip] {name} v{mv.version} @{profile}: test MAE {test_mae:.4f} RMSE {test_rmse:.4f} "
          f"(hold-last MAE {metrics['test_mae_hold_last']:.4f}); {result['epochs_run']} epochs, "
          f"fit {t_fit:.1f} s, pid {os.getpid()}")
    return {"registered_name": name, "version": str(mv.version), **metrics}
