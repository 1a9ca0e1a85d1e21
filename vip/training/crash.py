"""Train, evaluate and register the crash predictor: `python -m vip.train model=crash/gru`.

Steps (all numbers from conf/model/crash/gru.yaml and the chosen profile's budget):

1. Read the MARS-format file (`data.<source>.path`) into the tidy frame and cut it into
   balancing segments and rolling windows (`vip.training.crash_dataset`).
2. Split by person: held-out test people, validation people for early stopping, training people.
3. Fit the normalisation statistics on the training windows (stored in the module), then train
   with Adam on class-balanced *sampled* epochs (imbalance handled by sampling, unweighted BCE),
   early stopping on the validation people's ROC-AUC, best weights kept. Seeded (numpy + torch).
4. On the held-out people: ROC-AUC, precision at recall 0.85/0.90/0.95/0.99 (as Keras'
   PrecisionAtRecall: the best precision among thresholds reaching that recall), precision,
   recall and false-positive rate at the gate threshold (strict >), Brier score; ROC curve and
   reliability plot as artifacts.
5. Crash prevention (Wang et al.): every held-out crash (or a seeded sample of
   `max_prevention_crashes`), with the predictor evaluated on every
   50-Hz sample of the last `horizon_s` before it; a crash is "preceded by an alarm at least L
   before" if some window ending between horizon_s and L before the crash has p > threshold.
   Crashes whose segment is shorter than one window count as not preceded.
6. Log everything to the active MLflow run and register the module as `registered_name`, with
   the alias <profile>.
"""
from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from vip.config import ConfigError
from vip.data import loaders
from vip.models.crash_gru import CrashGRU
from vip.registry import describe_version, log_torch, set_alias
from vip.training import crash_dataset as cd

TRAIN_COMMAND = "python -m vip.train model=crash/gru"
WANG_2022_PRECISION_AT_RECALL = {0.85: 0.766, 0.90: 0.677, 0.95: 0.543, 0.99: 0.310}
WANG_2022_AUC = 0.9928


# ---------------------------------------------------------------------------------------------
# Configuration

def _get(c, key, default=None):
    v = OmegaConf.select(c, key, default=default) if isinstance(c, DictConfig) else _select(c, key, default)
    return OmegaConf.to_container(v, resolve=True) if OmegaConf.is_config(v) else v


def _select(d, key, default):
    for part in key.split("."):
        if not isinstance(d, dict) or part not in d:
            return default
        d = d[part]
    return d


def data_path(cfg) -> tuple[str, str | None]:
    source = _get(cfg, "model.source")
    path = _get(cfg, f"data.{source}.path")
    prof = _get(cfg, f"data.{source}.proficiency_path") or _get(cfg, f"data.{source}.proficiency")
    return path, prof


def validate(cfg) -> None:
    """One-line ConfigError for the crash-predictor model section (run before any store opens)."""
    m = _get(cfg, "model")
    w = m.get("window", {})
    for key in ("window_s", "horizon_s", "step_s", "sample_rate_hz"):
        v = w.get(key)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or v <= 0:
            raise ConfigError(f"model.window.{key}={v!r} is invalid: expected a number > 0")
    if w.get("censored") not in ("drop", "negative"):
        raise ConfigError(f"model.window.censored={w.get('censored')!r} is invalid: expected 'drop' or 'negative'")
    s = m.get("split", {})
    t, v = s.get("test_people_frac"), s.get("val_people_frac")
    for key, val in (("test_people_frac", t), ("val_people_frac", v)):
        if not isinstance(val, (int, float)) or not 0 < val < 1:
            raise ConfigError(f"model.split.{key}={val!r} is invalid: expected a fraction in (0, 1)")
    if t + v >= 1:
        raise ConfigError(f"model.split.val_people_frac={v!r} is invalid: test + val must leave training people")
    th = m.get("threshold")
    if not isinstance(th, (int, float)) or not 0 <= th <= 1:
        raise ConfigError(f"model.threshold={th!r} is invalid: expected a probability in [0, 1]")
    imb = m.get("imbalance", {})
    if imb.get("method") != "sampling":
        raise ConfigError(f"model.imbalance.method={imb.get('method')!r} is invalid: expected 'sampling'")
    share = imb.get("positive_share")
    if not isinstance(share, (int, float)) or not 0 < share < 1:
        raise ConfigError(f"model.imbalance.positive_share={share!r} is invalid: expected a fraction in (0, 1)")
    profile = _get(cfg, "profile")
    budget = (m.get("profiles") or {}).get(profile)
    if not isinstance(budget, dict):
        raise ConfigError(f"model.profiles.{profile} is missing: expected a budget for profile {profile!r}")
    for key in ("windows_per_epoch", "max_epochs", "patience"):
        val = budget.get(key)
        if not isinstance(val, int) or val < 1:
            raise ConfigError(f"model.profiles.{profile}.{key}={val!r} is invalid: expected a whole number ≥ 1")
    path, _ = data_path(cfg)
    source = m["source"]
    if path is None:
        raise ConfigError(f"data.{source}.path is missing: expected the MARS-format data file")
    if not Path(str(path)).exists():
        raise ConfigError(f"data.{source}.path={str(path)!r} does not exist: generate it with "
                          f"python -m vip.data.generate size=quick (or point it at the real file)")


# ---------------------------------------------------------------------------------------------
# Data

def load_windows(cfg):
    """Frame → segments → person split → (train, val, test WindowSets, split dict, segments)."""
    m = _get(cfg, "model")
    spec = cd.WindowSpec(**m["window"])
    path, prof = data_path(cfg)
    frame = loaders.load(path, proficiency_path=prof)
    return windows_from_frame(frame, spec, m["split"], int(_get(cfg, "seed")))


def windows_from_frame(frame, spec: cd.WindowSpec, split_cfg: dict, seed: int):
    segs = cd.segments(frame, spec.sample_rate_hz)
    strata = None
    col = split_cfg.get("stratify")
    if col and col in frame.columns:
        strata = frame.groupby("subject", observed=True)[col].first().astype(str).to_dict()
    roles = cd.split_people([s.subject for s in segs], split_cfg["test_people_frac"],
                            split_cfg["val_people_frac"], seed, strata)
    ws = cd.build_windows(segs, spec)
    role = np.array([roles[s] for s in ws.subject]) if len(ws) else np.zeros(0, dtype=object)
    parts = {r: ws.subset(role == r) for r in ("train", "val", "test")}
    return parts, roles, segs, spec


# ---------------------------------------------------------------------------------------------
# Metrics

def precision_at_recall(y: np.ndarray, p: np.ndarray, recall: float) -> float:
    """Best precision over thresholds whose recall is ≥ `recall` (Keras PrecisionAtRecall)."""
    from sklearn.metrics import precision_recall_curve

    prec, rec, _ = precision_recall_curve(y, p)
    ok = rec >= recall - 1e-12
    return float(prec[ok].max()) if ok.any() else float("nan")


def classification_metrics(y: np.ndarray, p: np.ndarray, threshold: float, recalls) -> dict:
    from sklearn.metrics import brier_score_loss, roc_auc_score

    y = y.astype(int)
    out = {"n_windows": int(len(y)), "positive_rate": float(y.mean()) if len(y) else float("nan")}
    if len(np.unique(y)) < 2:
        out["roc_auc"] = float("nan")
        return out
    out["roc_auc"] = float(roc_auc_score(y, p))
    for r in recalls:
        out[f"precision_at_recall_{r:.2f}"] = precision_at_recall(y, p, r)
    alarm = p > threshold
    tp, fp = int((alarm & (y == 1)).sum()), int((alarm & (y == 0)).sum())
    fn, tn = int((~alarm & (y == 1)).sum()), int((~alarm & (y == 0)).sum())
    out["fpr_at_threshold"] = fp / max(fp + tn, 1)
    out["recall_at_threshold"] = tp / max(tp + fn, 1)
    out["precision_at_threshold"] = tp / max(tp + fp, 1) if tp + fp else float("nan")
    out["brier"] = float(brier_score_loss(y, p))
    return out


def crash_prevention(model: CrashGRU, segs: list[cd.Segment], test_people: set[str], spec: cd.WindowSpec,
                     threshold: float, leads_s, max_crashes: int | None = None, seed: int = 0) -> dict:
    """Share of held-out crashes preceded by an alarm at least L before (see module docstring).

    max_crashes: analyse a seeded random sample of that many held-out crashes (the full synthetic
    MARS population has ~10⁴ held-out crashes × 40 windows each)."""
    held = [s for s in segs if s.subject in test_people and s.crash_t_s is not None]
    if max_crashes is not None and len(held) > max_crashes:
        pick = np.random.default_rng(seed).choice(len(held), max_crashes, replace=False)
        held = [held[i] for i in np.sort(pick)]
    n_crashes = len(held)
    near = cd.build_windows(held, spec, step_samples=1, only_near_crash=True)
    out = {"n_crashes": n_crashes,
           "n_crashes_without_window": n_crashes - len(np.unique(near.crash_id))}
    if n_crashes == 0:
        return out
    p = model.predict_proba(near.gather()) if len(near) else np.zeros(0)
    alarm = p > threshold
    for lead in leads_s:
        hit = alarm & (near.time_to_crash_s >= lead - 1e-6)
        preceded = len(np.unique(near.crash_id[hit]))
        out[f"prevention_share_{int(round(lead * 1000))}ms"] = preceded / n_crashes
    return out


# ---------------------------------------------------------------------------------------------
# Training

def _sample_epoch(y: np.ndarray, n: int, positive_share: float, rng: np.random.Generator) -> np.ndarray:
    """n window indices drawn with replacement, positives making up `positive_share` of them."""
    pos, neg = np.flatnonzero(y > 0.5), np.flatnonzero(y <= 0.5)
    if len(pos) == 0 or len(neg) == 0:
        return rng.integers(len(y), size=n)
    n_pos = int(round(positive_share * n))
    idx = np.concatenate([rng.choice(pos, n_pos), rng.choice(neg, n - n_pos)])
    rng.shuffle(idx)
    return idx


def _subsample(ws: cd.WindowSet, n: int | None, rng: np.random.Generator) -> cd.WindowSet:
    if n is None or len(ws) <= n:
        return ws
    keep = np.zeros(len(ws), dtype=bool)
    keep[rng.choice(len(ws), n, replace=False)] = True
    return ws.subset(keep)


def fit(train: cd.WindowSet, val: cd.WindowSet, spec: cd.WindowSpec, arch: dict, optim: dict,
        imbalance: dict, budget: dict, seed: int, progress: bool = True):
    """Train a CrashGRU; returns (model with the best validation weights, history rows)."""
    from sklearn.metrics import roc_auc_score

    rng = np.random.default_rng(seed)
    torch.manual_seed(seed)
    model = CrashGRU(hidden=arch["hidden"], layers=arch["layers"], dropout=arch["dropout"], dense=arch["dense"],
                     sample_rate_hz=spec.sample_rate_hz, window_s=spec.window_s, horizon_s=spec.horizon_s)
    stats_idx = rng.choice(len(train), min(len(train), 20000), replace=False)
    model.fit_normalization(train.gather(stats_idx))
    opt = torch.optim.Adam(model.parameters(), lr=optim["lr"], betas=(0.9, 0.999), eps=1e-7)
    loss_fn = torch.nn.BCEWithLogitsLoss()
    val = _subsample(val, budget.get("max_val_windows"), rng)
    val_x, val_y = val.gather(), val.label
    bs = int(optim["batch_size"])
    max_s = 60.0 * float(budget.get("max_minutes") or np.inf)
    best_auc, best_state, best_epoch, stale = -np.inf, None, 0, 0
    history = []
    t0 = time.perf_counter()
    for epoch in range(1, int(budget["max_epochs"]) + 1):
        model.train()
        idx = _sample_epoch(train.label, int(budget["windows_per_epoch"]), imbalance["positive_share"], rng)
        total, seen = 0.0, 0
        bar = tqdm(range(0, len(idx), bs), desc=f"crash_gru epoch {epoch}", leave=False, disable=not progress,
                   mininterval=2.0)
        for i in bar:
            b = idx[i:i + bs]
            xb = torch.from_numpy(train.gather(b))
            yb = torch.from_numpy(train.label[b])
            opt.zero_grad()
            loss = loss_fn(model.logits(xb), yb)
            loss.backward()
            opt.step()
            total += loss.item() * len(b)
            seen += len(b)
            if time.perf_counter() - t0 > max_s:
                break
        p = model.predict_proba(val_x)
        auc = float(roc_auc_score(val_y, p)) if len(np.unique(val_y)) == 2 else float("nan")
        history.append({"epoch": epoch, "train_loss": total / max(seen, 1), "val_roc_auc": auc,
                        "elapsed_s": time.perf_counter() - t0})
        if progress:
            tqdm.write(f"[crash_gru] epoch {epoch}: train loss {total / max(seen, 1):.4f}, val AUC {auc:.4f} "
                       f"({time.perf_counter() - t0:.0f} s)")
        if not np.isnan(auc) and auc > best_auc + 1e-4 or best_state is None:
            best_auc, best_epoch, stale = (auc if not np.isnan(auc) else -np.inf), epoch, 0
            best_state = {k: v.detach().clone() for k, v in model.state_dict().items()}
        else:
            stale += 1
        if stale >= int(budget["patience"]) or time.perf_counter() - t0 > max_s:
            break
    model.load_state_dict(best_state)
    model.eval()
    return model, history, best_epoch


# ---------------------------------------------------------------------------------------------
# Plots

def _plots(y: np.ndarray, p: np.ndarray, out: Path, auc: float, threshold: float) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from sklearn.calibration import calibration_curve
    from sklearn.metrics import roc_curve

    files = []
    fpr, tpr, thr = roc_curve(y, p)
    fig, ax = plt.subplots(figsize=(4.5, 4.5))
    ax.plot(fpr, tpr, lw=1.5, label=f"GRU (AUC {auc:.3f})")
    ax.plot([0, 1], [0, 1], "k:", lw=0.8)
    k = np.searchsorted(-thr, -threshold)  # first threshold ≤ the gate's
    if 0 < k < len(fpr):
        ax.plot(fpr[k], tpr[k], "o", color="C3", label=f"p > {threshold:g}")
    ax.set(xlabel="false-positive rate", ylabel="true-positive rate (recall)",
           title="Crash predictor, held-out people")
    ax.legend(loc="lower right")
    fig.tight_layout()
    files.append(out / "roc_curve.png")
    fig.savefig(files[-1], dpi=120)
    plt.close(fig)

    frac, mean_p = calibration_curve(y, p, n_bins=10, strategy="uniform")
    fig, ax = plt.subplots(figsize=(4.5, 4.5))
    ax.plot([0, 1], [0, 1], "k:", lw=0.8, label="perfectly calibrated")
    ax.plot(mean_p, frac, "o-", label="GRU")
    ax.axvline(threshold, color="C3", lw=0.8, ls="--", label=f"gate threshold {threshold:g}")
    ax.set(xlabel="predicted probability", ylabel="observed share of crash windows",
           title=f"Reliability (held-out base rate {y.mean():.3f})")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    files.append(out / "reliability.png")
    fig.savefig(files[-1], dpi=120)
    plt.close(fig)
    return files


# ---------------------------------------------------------------------------------------------
# Entry point

def trainer(cfg) -> dict:
    """Train → evaluate on held-out people → log to the active MLflow run → register."""
    import mlflow

    m = _get(cfg, "model")
    profile = str(_get(cfg, "profile"))
    budget = m["profiles"][profile]
    seed = int(_get(cfg, "seed"))
    torch.set_num_threads(int(m["threads"]))
    t0 = time.perf_counter()
    parts, roles, segs, spec = load_windows(cfg)
    train, val, test = parts["train"], parts["val"], parts["test"]
    for name, ws in parts.items():
        if len(ws) == 0 or len(np.unique(ws.label)) < 2:
            raise ValueError(f"the {name} people have {len(ws)} windows and "
                             f"{int(ws.label.sum()) if len(ws) else 0} crash windows: need both classes")
    t_data = time.perf_counter() - t0
    model, history, best_epoch = fit(train, val, spec, m["architecture"], m["optim"], m["imbalance"], budget, seed)
    t_train = time.perf_counter() - t0 - t_data

    rng = np.random.default_rng(seed + 1)
    test_eval = _subsample(test, budget.get("max_test_windows"), rng)
    p = model.predict_proba(test_eval.gather())
    y = test_eval.label.astype(int)
    metrics = classification_metrics(y, p, m["threshold"], m["recalls"])
    if test_eval.padded is not None and test_eval.padded.any():
        # Comparable with predictors trained without start padding (Wang et al.'s windows).
        full = ~test_eval.padded
        sub = classification_metrics(y[full], p[full], m["threshold"], m["recalls"])
        metrics["roc_auc_full_window"] = sub["roc_auc"]
        metrics["fpr_at_threshold_full_window"] = sub.get("fpr_at_threshold", float("nan"))
        metrics["padded_window_share"] = float(test_eval.padded.mean())
    test_people = {s for s, r in roles.items() if r == "test"}
    metrics.update(crash_prevention(model, segs, test_people, spec, m["threshold"], m["prevention_leads_s"],
                                    budget.get("max_prevention_crashes"), seed))
    metrics.update({
        "n_people_train": sum(r == "train" for r in roles.values()),
        "n_people_val": sum(r == "val" for r in roles.values()),
        "n_people_test": len(test_people),
        "n_windows_train": len(train), "n_windows_val": len(val), "n_windows_test": len(test),
        "train_positive_rate": float(train.label.mean()),
        "best_epoch": best_epoch, "epochs_run": len(history),
        "time_data_s": t_data, "time_train_s": t_train,
    })
    metrics["time_total_s"] = time.perf_counter() - t0

    run_metrics = {k: float(v) for k, v in metrics.items() if isinstance(v, (int, float)) and np.isfinite(v)}
    mlflow.log_metrics({f"test_{k}" if not k.startswith(("n_", "time_", "best_", "epochs_", "train_")) else k: v
                        for k, v in run_metrics.items()})
    for row in history:
        mlflow.log_metrics({"train_loss": row["train_loss"], "val_roc_auc": row["val_roc_auc"]},
                           step=row["epoch"])
    mlflow.log_params({"imbalance": "sampling", "split": "by person",
                       "test_people": ",".join(sorted(test_people))})
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        _plots(y, p, out, metrics["roc_auc"], m["threshold"])
        table = ["recall,precision_vip,precision_wang2022"]
        for r in m["recalls"]:
            table.append(f"{r:.2f},{metrics[f'precision_at_recall_{r:.2f}']:.4f},"
                         f"{WANG_2022_PRECISION_AT_RECALL.get(round(r, 2), float('nan'))}")
        (out / "precision_at_recall.csv").write_text("\n".join(table) + "\n")
        (out / "metrics.json").write_text(json.dumps(metrics, indent=2, default=float))
        (out / "history.json").write_text(json.dumps(history, indent=2))
        (out / "split.json").write_text(json.dumps(roles, indent=2, sort_keys=True))
        mlflow.log_artifacts(str(out), artifact_path="evaluation")
    mv = log_torch(model, m["registered_name"])
    command = f"python -m vip.train model=crash/gru profile={profile}"
    describe_version(
        m["registered_name"], mv.version,
        {"window_s": spec.window_s, "horizon_s": spec.horizon_s, "sample_rate_hz": spec.sample_rate_hz,
         "threshold": m["threshold"], "seed": seed, "profile": profile, "test_roc_auc": f"{metrics['roc_auc']:.4f}",
         "test_fpr_at_threshold": f"{metrics['fpr_at_threshold']:.4f}", "train_command": command},
        f"Crash predictor (stacked GRU, Wang et al. 2022): P(crash within {spec.horizon_s:g} s) from "
        f"[ω, θ, d, destabilizing] over the last {spec.window_s:g} s at {spec.sample_rate_hz:g} Hz; gates the "
        f"assistants' cues. Held-out people: ROC-AUC {metrics['roc_auc']:.3f}, false-positive rate "
        f"{metrics['fpr_at_threshold']:.3f} at p > {m['threshold']:g}. Profile {profile}, seed {seed}. "
        f"Train: {command}",
        model_description="crash predictor gating the assistants' cues; trained by: python -m vip.train model=crash/gru")
    set_alias(m["registered_name"], profile, mv.version)
    metrics["model_version"] = int(mv.version)
    print(f"[crash_gru] held-out AUC {metrics['roc_auc']:.4f}; precision@recall "
          + ", ".join(f"{r:.2f}: {metrics[f'precision_at_recall_{r:.2f}']:.3f}" for r in m["recalls"])
          + f"; FPR@{m['threshold']:g} {metrics['fpr_at_threshold']:.3f}; prevention "
          + ", ".join(f"{k[len('prevention_share_'):]} {v:.3f}" for k, v in metrics.items()
                      if k.startswith("prevention_share_"))
          + f"; registered {m['registered_name']} v{mv.version} @{profile}")
    return {k: metrics[k] for k in ("roc_auc", "fpr_at_threshold", "model_version")}
