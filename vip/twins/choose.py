"""Choosing the MARS twins from the DL zoo: solo features → k-means → one exemplar per group.

Paper §4.2.1 (REF chose the exemplars by hand; here the rule is code): every MARS zoo model flies
solo, k-means (k = 3) on the z-scored features, the clusters labelled by the paper's rule (most
oscillation + largest mean |d| → Bad, least → Good, the other Medium), and per group the exemplar
among the models trained on the matching subset, ranked by fidelity error against the group's
synthetic people (vip.twins.fidelity), then confirmed on longer flights at each sampling spread.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from mlflow.tracking import MlflowClient
from sklearn.cluster import KMeans

from vip.mlflow_names import Model
from vip.models.zoo import fmt_seconds, parse_registered_name
from vip.solo_flights import FEATURES
from vip.twins.fidelity import GROUPS, SUBSET_OF_GROUP, fidelity_error

OSCILLATION = ("sd_theta_deg", "mean_abs_omega_deg_s", "rms_omega_deg_s")
PAPER_EXEMPLARS = {"good": ("lstm", "good", 0.2, 0.0), "med": ("gru", "med", 0.3, 0.1), "bad": ("mlp", "bad", 0.5, 0.0)}
N_CLUSTERS = 3       # one per proficiency group
KMEANS_SEED = 0      # k-means' random_state: the clusters are part of the method, not a draw
ZOO_COMMAND = "python -m vip.train -m experiment=dl_zoo"


class NoZooModel(RuntimeError):
    """The registry holds no zoo model to choose from (or none of a group's subset)."""


def paper_label(arch: str, subset: str, window_s: float, future_s: float) -> str:
    """The paper's name of a zoo model, e.g. LSTM-G-0.2, GRU-M-0.3f0.1."""
    sub = {"good": "G", "med": "M", "bad": "B", "good_med": "GM", "good_med_bad": "GMB"}[subset]
    w = fmt_seconds(window_s) + (f"f{fmt_seconds(future_s)}" if future_s > 0 else "")
    return f"{arch.upper()}-{sub}-{w}"


@dataclass
class Choice:
    """One group's exemplar and how it was found (rows are indices of the zoo table)."""

    index: int                       # the exemplar's row
    reference: str                   # "synthetic people" | "cluster centroid": what it was ranked against
    fallback: bool = False           # no model of the matching subset in the group's cluster
    outside_cluster: bool = False    # chosen among every matching-subset model (none in the cluster passed)
    ranked: list[int] = field(default_factory=list)     # the pool, best first
    matching: list[int] = field(default_factory=list)   # every matching-subset model, best first
    in_cluster: frozenset[int] | None = None            # the rows of the group's cluster
    spread: float = 1.0              # the sampling spread chosen with the exemplar
    confirmed: dict[tuple[int, float], dict] = field(default_factory=dict)  # (row, spread) → features + error


def zoo_versions(source: str = "mars") -> list:
    """(parsed name, ModelVersion) of the newest non-assistant version of every
    `vip-dl-*-<source>` zoo model (no variant), by name."""
    client = MlflowClient()
    out = []
    for rm in client.search_registered_models(filter_string=f"name LIKE '{Model.DL}%'", max_results=1000):
        p = parse_registered_name(rm.name)
        if p is None or p["source"] != source or p["variant"]:
            continue
        versions = client.search_model_versions(f"name = '{rm.name}'", order_by=["version_number DESC"])
        versions = [v for v in versions if v.tags.get("instance") != "assistant"]
        if versions:
            out.append((p, versions[0]))
    return sorted(out, key=lambda pv: pv[1].name)


def zoo_row(p: dict, mv, feats: dict) -> dict:
    """One zoo model's row of the selection table: its name, shape, paper label and solo features."""
    return {"name": mv.name, "version": mv.version, "arch": p["arch"], "subset": p["subset"],
            "window_s": p["window_s"], "future_s": p["future_s"],
            "label": paper_label(p["arch"], p["subset"], p["window_s"], p["future_s"]),
            "test_mae": mv.tags.get("test_mae", "?"), **feats}


def zscore(x: np.ndarray, ref: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ref = x if ref is None else ref
    mu, sd = ref.mean(0), ref.std(0)
    sd = np.where(sd > 1e-12, sd, 1.0)
    return (x - mu) / sd, mu, sd


def label_clusters(z: pd.DataFrame, labels: np.ndarray) -> dict[int, str]:
    """Cluster id → good / med / bad by centroid oscillation + mean |d| (paper's rule)."""
    score = {}
    for c in np.unique(labels):
        cen = z[labels == c].mean()
        score[int(c)] = float(cen[list(OSCILLATION)].mean() + cen["mean_abs_d"])
    order = sorted(score, key=score.get)
    names = {order[0]: "good", order[-1]: "bad"}
    for c in order[1:-1]:
        names[c] = "med"
    return names


def select(table: pd.DataFrame, references: dict[str, pd.Series], tolerance: float) -> tuple[pd.DataFrame, dict]:
    """k-means + labels + exemplar candidates. `table`: one row per model with FEATURES, arch, subset, …

    Per group, the candidates are the models of the matching subset in the cluster of that label,
    ranked by `fidelity_error` against the group's synthetic people (by z-space distance to the
    cluster centroid when there are no references). If no member of that pool is within
    `tolerance` while a matching-subset model elsewhere is, the pool becomes every matching-subset
    model and the choice is marked `outside_cluster` (k-means over a zoo of under-trained models
    can put every good twin in one cluster). Returns (the table with `cluster` and `score_<group>`
    columns, {group: Choice})."""
    X = table[list(FEATURES)].to_numpy(float)
    Z, mu, sd = zscore(X)
    km = KMeans(n_clusters=N_CLUSTERS, random_state=KMEANS_SEED, n_init="auto").fit(Z)
    zt = pd.DataFrame(Z, columns=FEATURES, index=table.index)
    names = label_clusters(zt, km.labels_)
    table = table.copy()
    table["cluster"] = [names[int(c)] for c in km.labels_]
    choice = {}
    for g in GROUPS:
        ref = references.get(g)
        if ref is not None:
            score = np.array([fidelity_error(r, ref) for _, r in table.iterrows()])
        else:
            target = zt[table["cluster"] == g].mean().to_numpy()
            score = np.sqrt(((Z - target) ** 2).sum(1))
        table[f"score_{g}"] = score
        matching = (table["subset"] == SUBSET_OF_GROUP[g]).to_numpy()
        if not matching.any():
            raise NoZooModel(f"no zoo model trained on the {g} subset: train the zoo first ({ZOO_COMMAND})")
        pool = matching & (table["cluster"] == g).to_numpy()
        fallback = not pool.any()
        outside = False
        if ref is not None and not fallback and not (score[pool] <= tolerance).any() \
                and (score[matching] <= tolerance).any():
            outside = True
        if fallback or outside:
            pool = matching
        ranked = [table.index[i] for i in np.flatnonzero(pool)[np.argsort(score[pool], kind="stable")]]
        everywhere = [table.index[i] for i in np.flatnonzero(matching)[np.argsort(score[matching], kind="stable")]]
        choice[g] = Choice(index=ranked[0], ranked=ranked, matching=everywhere, fallback=fallback,
                           outside_cluster=outside,
                           in_cluster=frozenset(table.index[(table["cluster"] == g).to_numpy()]),
                           reference="synthetic people" if ref is not None else "cluster centroid")
    return table, choice


def confirm(table: pd.DataFrame, choice: dict[str, Choice], references: dict, fly_candidates, top: int,
            spreads: tuple[float, ...], tolerance: float) -> None:
    """Re-fly the `top` best candidates of each group with more trials (3 trials put a Good
    group's ~5 crashes at ±45 % Poisson noise), each at every sampling `spread`, and re-rank the
    (candidate, spread) pairs on those flights. If none is within `tolerance`, the `top` best
    models of the matching subset outside the pool are flown too and the choice is marked
    `outside_cluster` when one of them wins. Updates each Choice in place (index, spread,
    confirmed). `fly_candidates([(row, spread), …])` → their solo features, in order."""
    for g, ch in choice.items():
        ref = references.get(g)
        if ref is None:
            continue
        order = ch.ranked + [i for i in ch.matching if i not in ch.ranked]
        flights = {}

        def fly_all(indices):
            keys = [(i, sp) for i in indices for sp in spreads]
            flights.update(zip(keys, fly_candidates([(table.loc[i], sp) for i, sp in keys])))

        fly_all(ch.ranked[:max(top, 1)])
        errs = {key: fidelity_error(f, ref) for key, f in flights.items()}
        if min(errs.values()) > tolerance:
            fly_all([i for i in ch.matching if i not in ch.ranked][:max(top, 1)])
            errs = {key: fidelity_error(f, ref) for key, f in flights.items()}
        best = min(errs, key=lambda k: (errs[k], order.index(k[0]), -k[1]))
        ch.index, ch.spread = best
        ch.confirmed = {key: {"error": errs[key], **flights[key]} for key in flights}
        if ch.in_cluster is not None:
            ch.outside_cluster = best[0] not in ch.in_cluster
