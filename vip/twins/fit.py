"""Training and registering the twins: role versions, VIP twins warm-started from the MARS twins,
and the Good assistant instance.

Every training goes through `vip.train` in this process (one training at a time, no second
interpreter), so a model already trained with the same config and data is reused, not retrained.
A role version (`vip-twin-<group>-<source>`) points at a zoo network and carries its twin card
(vip.policies.twin_card): the network and the sampling spread chosen with it.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from mlflow.exceptions import MlflowException
from mlflow.tracking import MlflowClient
from omegaconf import open_dict

from vip.config import CONF_DIR
from vip import registry
from vip.mlflow_names import Tag
from vip.training import job
from vip.models.zoo import fmt_seconds, parse_registered_name
from vip.policies.twin_card import TwinCard
from vip.twins.choose import Choice
from vip.twins.fidelity import fidelity_error

ROLE_DESCRIPTION = "digital-twin role; versions point at zoo networks"


@dataclass(frozen=True)
class ZooNetwork:
    """A registered zoo network a twin is, or continues from: its shape and `<name>/<version>`."""

    arch: str
    subset: str
    window_s: float
    future_s: float
    network: str

    @classmethod
    def of(cls, network: str) -> ZooNetwork:
        p = parse_registered_name(network.rpartition("/")[0])
        return cls(p["arch"], p["subset"], p["window_s"], p["future_s"], network)


@dataclass
class Trained:
    """A model this selection trained (or reused from an earlier identical training)."""

    registered_name: str
    version: str
    test_mae: float
    time_fit_s: float
    continued_from: str | None = None           # VIP twins: the MARS network it was warm-started from
    spread: float | None = None                 # VIP twins: the spread chosen with it
    spread_flights: dict[float, dict] = field(default_factory=dict)  # spread → features + error
    error: float | None = None                  # VIP twins: the fidelity error at `spread`


def train(overrides: list[str], sections: dict[str, dict]) -> Trained:
    """Compose `vip.train`'s config with `overrides`, replace its `sections` (physics, data,
    tracking: the selection's own, so one store and one data set serve both) and train."""
    if GlobalHydra.instance().is_initialized():  # inside the select_pilots app: its conf/ is ours
        cfg = compose(config_name="train", overrides=overrides)
    else:
        with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
            cfg = compose(config_name="train", overrides=overrides)
    with open_dict(cfg):
        for key, section in sections.items():
            cfg[key] = section
    job.validate_train(cfg)
    out = job.train(cfg)
    if not out or "failed" in out:
        raise RuntimeError(f"training failed: {' '.join(overrides)}")
    if "skipped" in out:  # already trained with this config and data: reuse that run's model
        client = MlflowClient()
        run = client.get_run(out["skipped"])
        name = run.data.tags[Tag.REGISTERED_NAME]
        mv = client.search_model_versions(f"name = '{name}' and run_id = '{run.info.run_id}'")[0]
        out = {"registered_name": name, "version": str(mv.version), **run.data.metrics}
    return Trained(registered_name=out["registered_name"], version=str(out["version"]),
                   test_mae=float(out["test_mae"]), time_fit_s=float(out["time_fit_s"]))


def model_overrides(p: ZooNetwork, source: str, subset: str) -> list[str]:
    """vip.train overrides of a DL model of `p`'s architecture, window and horizon."""
    return [f"model=dl/{p.arch}", f"model.subset={subset}", f"model.window_s={fmt_seconds(p.window_s)}",
            f"model.future_s={fmt_seconds(p.future_s)}", f"model.source={source}"]


def vip_twin_overrides(chosen: ZooNetwork, people_per_group: int, lr: float) -> list[str]:
    """A VIP twin continues from its group's MARS twin, at that twin's rate, on the VIP data of
    `people_per_group` people: 3 people are too few to learn a twin from scratch (at 200 Hz a
    fresh MLP overfits in its first epoch and crashes ~20× more than the people it copies)."""
    mv = registry.resolve(f"models:/{chosen.network}")
    rate = float(mv.tags.get("sample_rate_hz", 50.0))
    return [f"model.people_per_group={people_per_group}", f"model.sample_rate_hz={rate:g}",
            f"model.init_from=models:/{chosen.network}", f"model.lr={lr:g}"]


def point_role(role: str, alias: str, mv, spread: float):
    """A version of the role model (e.g. vip-twin-good-mars) pointing at mv's network, with its
    twin card (network, spread); alias on both the role version and the network's version.

    The newest role version that already holds this card is reused rather than a new one made:
    the role version is part of the cells' resume keys (vip.registry.resolved_version), so a
    selection run again that chooses the same network and spread leaves the cells' keys as they
    were and `make reproduce` run again skips the cells it has, as it skips the trained models."""
    client = MlflowClient()
    try:
        client.create_registered_model(role, description=ROLE_DESCRIPTION)
    except MlflowException:
        pass
    tags = TwinCard(network=f"{mv.name}/{mv.version}", spread=float(spread)).tags()
    same = [v for v in client.search_model_versions(f"name = '{role}'")
            if {k: (v.tags or {}).get(k) for k in tags} == tags]
    if same:
        rv = max(same, key=lambda v: int(v.version))
    else:
        kwargs = {"model_id": mv.model_id} if getattr(mv, "model_id", None) else {}
        rv = client.create_model_version(role, source=mv.source, run_id=mv.run_id, tags=tags, **kwargs)
    client.set_registered_model_alias(role, alias, rv.version)
    client.set_registered_model_alias(mv.name, alias, mv.version)
    return rv


def mark_assistant_instance(trained: Trained) -> None:
    """Tag a retrained Good network as the assistant instance (the zoo's selection skips it)."""
    MlflowClient().set_model_version_tag(trained.registered_name, trained.version, "instance", "assistant")


def vip_twin_sources(choice: Choice) -> list[int]:
    """Zoo rows a VIP twin may continue from, best first: the group's MARS twin, then the other
    confirmed candidates by their best confirmed fidelity error."""
    best: dict[int, float] = {}
    for (i, _sp), c in choice.confirmed.items():
        best[i] = min(best.get(i, np.inf), float(c["error"]))
    rest = sorted((i for i in best if i != choice.index), key=lambda i: (best[i], i))
    return [choice.index, *rest]


def pick_vip_twin(sources: list, fit_and_fly, tries: int, tolerance: float) -> tuple:
    """Warm-start VIP twins from `sources` in order until one is within `tolerance` (at most
    `tries`); the one with the smallest fidelity error wins. `fit_and_fly(source)` → a Trained
    (or anything with `error`, its best spread's fidelity error). Returns (winner, every try)."""
    tried = []
    for src in sources[:max(tries, 1)]:
        tried.append(fit_and_fly(src))
        if tried[-1].error <= tolerance:
            break
    return min(tried, key=lambda t: t.error), tried


def best_spread(fly_spreads, ref, spreads: tuple[float, ...]) -> tuple[float, dict, dict]:
    """The sampling spread whose flight is nearest the people: (spread, its features, all flights).
    `fly_spreads(spreads)` → the features of a flight at each spread, in order."""
    flights = dict(zip(spreads, fly_spreads(spreads)))
    sp = min(flights, key=lambda k: (fidelity_error(flights[k], ref), -k))
    return sp, flights[sp], flights
