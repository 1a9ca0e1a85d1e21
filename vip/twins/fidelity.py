"""How near a twin flies to the people it stands for: the fidelity measure of the pilot selection.

A twin's fidelity is the relative difference (twin − people) / people of its solo metrics over
FIDELITY, the people being its group's synthetic people (`vip.data.synthetic`, the same people as
in the generated files) flown on the same trials in the same physics — the framework's stand-in
for the paper's "VIP performance characterisation of that proficiency group". The largest of the
differences is the fidelity error: it ranks exemplar candidates and spreads, and a twin passes
when it is within the selection's `tolerance` (conf/select_pilots.yaml).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from vip.data import generate, synthetic

GROUPS = ("good", "med", "bad")
SUBSET_OF_GROUP = {"good": "good", "med": "med", "bad": "bad"}  # proficiency group → zoo training subset
SYNTH_GROUP = {"good": "good", "med": "medium", "bad": "bad"}    # → vip.data.synthetic's group name
FIDELITY = ("crashes", "pct_destab", "mean_abs_theta_deg", "rms_omega_deg_s")


def relative_difference(twin: float, people: float) -> float:
    """(twin − people) / people; 0 when both are 0, ±inf when only the people's value is."""
    twin, people = float(twin), float(people)
    if abs(people) > 1e-9:
        return (twin - people) / people
    return 0.0 if abs(twin) < 1e-9 else np.inf


def fidelity_error(feats, ref) -> float:
    """The largest |relative difference| over the FIDELITY metrics: the acceptance criterion of a
    twin (≤ tolerance passes), and so the exemplar score."""
    return float(max(abs(relative_difference(feats[k], ref[k])) for k in FIDELITY))


@dataclass(frozen=True)
class TwinFidelity:
    """One twin's solo metrics beside its people's (per-person metrics averaged)."""

    twin: dict
    people: dict
    rel: dict           # FIDELITY metric → relative difference
    ok: bool            # every FIDELITY metric within the tolerance
    n_people: int
    ids: str            # the people's ids, comma-separated
    network: str        # `<name>/<version>` the twin's role version points at


def twin_fidelity(twin: dict, people: pd.DataFrame, tolerance: float, ids: str, network: str) -> TwinFidelity:
    """`twin`: its solo features; `people`: per-person solo metrics (one row per person)."""
    ref = people.mean()
    rel = {k: float(relative_difference(twin[k], ref[k])) for k in FIDELITY}
    ok = all(abs(r) <= tolerance for r in rel.values())
    return TwinFidelity(twin=twin, people=ref.to_dict(), rel=rel, ok=ok, n_people=len(people), ids=ids,
                        network=network)


def synthetic_people(source: str, group: str, population_seed: int, per_group: int | None = None):
    """The generated files' people of one group (MARS: all of the group; VIP: the first
    `per_group`, the ones the VIP twins are trained on): (their parameters, their ids)."""
    people = generate.mars_people() if source == "mars" else generate.vip_people()
    chosen = [p for p in people if p.group == SYNTH_GROUP[group]]
    if per_group is not None:
        chosen = chosen[:per_group]
    return [synthetic.draw_person(p.group, p.index, population_seed) for p in chosen], [p.ppt_id for p in chosen]
