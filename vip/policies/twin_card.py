"""The twin card: what the pilot selection decided about a digital-twin role version, as a typed value.

A twin role (`vip-twin-<group>-<source>`, e.g. `models:/vip-twin-good-mars@good_mars`) is a
registered model whose versions point at zoo networks. `vip.select_pilots` writes, with each role
version, a card of two declared fields, stored as the version's tags of the same names:

    network  `<name>/<version>` of the zoo network the role version points at
    spread   the scale (dimensionless, ≥ 0) of the mixture components' SDs the twin draws with
             (vip.models.dl_common.DeflectionRegressor.sample), chosen with the exemplar

`TwinCard.tags()` is the only writer (vip.twins.fit.point_role) and `twin_card(model)` the only
reader (vip.policies.dl.dl_policy for a pilot config with `spread: null`, and the selection's
fidelity stage). Why typed and checked: a twin flown at a spread nobody chose gives the grid
wrong numbers without any error, so a missing or invalid field is a `TwinCardError` of one line
naming the model and the field, never a default. Both fields are part of a cell's resume key
(vip.registry.resolved_version), so a new card reruns the twin's cells.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from vip.registry import ModelNotRegistered, resolve

FIELDS = ("network", "spread")
SELECT_COMMAND = "python -m vip.select_pilots"


class TwinCardError(ModelNotRegistered):
    """A role version's card is missing a field or holds an invalid one. A kind of
    ModelNotRegistered (as vip.registry.PickledModel): every entry point reports it as one line,
    and the remedy is the same — run the selection again."""


@dataclass(frozen=True)
class TwinCard:
    network: str   # `<name>/<version>` of the zoo network
    spread: float  # SD scale of the twin's draws (≥ 0)

    def __post_init__(self):
        name, _, version = self.network.rpartition("/")
        if not (name and version):
            raise ValueError(f"network={self.network!r}: expected <name>/<version>")
        if not (isinstance(self.spread, (int, float)) and math.isfinite(self.spread) and self.spread >= 0):
            raise ValueError(f"spread={self.spread!r}: expected a number ≥ 0")

    def tags(self) -> dict[str, str]:
        """The card as the role version's tags. The spread is written as `{:g}` (the selection's
        spreads, 1 … 0.5, read back bit for bit), or in full when `{:g}` would round it."""
        short = f"{self.spread:g}"
        return {"network": self.network, "spread": short if float(short) == self.spread else repr(float(self.spread))}


def card_of_version(mv, model: str) -> TwinCard:
    """The card of a resolved role version (`model`: how it was named, for the message)."""
    tags = getattr(mv, "tags", None) or {}
    where = f"twin card of '{model}' (version {mv.name}/{mv.version})"
    for key in FIELDS:
        if not str(tags.get(key) or "").strip():
            raise TwinCardError(f"{where}: field '{key}' is missing; expected the twin role of a pilot "
                                f"selection ({SELECT_COMMAND})")
    try:
        return TwinCard(network=str(tags["network"]), spread=_number(tags["spread"]))
    except ValueError as e:  # TwinCard names the field: "spread='wide': expected a number ≥ 0"
        raise TwinCardError(f"{where}: field {e}; run the selection again ({SELECT_COMMAND})") from None


def _number(text: str) -> float | str:
    try:
        return float(text)
    except ValueError:
        return text


def twin_card(model: str, train_command: str | None = SELECT_COMMAND) -> TwinCard:
    """The card of the role version `model` names (ModelNotRegistered if there is none)."""
    return card_of_version(resolve(model, train_command), model)
