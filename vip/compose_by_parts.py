"""A sweep's cell configs composed from their parts: one Hydra compose per option, not per cell.

Why: composing one cell's config costs ~0.15 s of Hydra, and a sweep's preflight composes every
cell before anything runs (the sensitivity sweep's 594 cells: about a minute). The cells of a
sweep differ only in a few overrides — its axes: `pilot=`, `assistant=`, `response=` — on
otherwise equal ones, and each option of an axis writes only its own part of the config (`pilot`,
`assistant`; `trial` for a pilot-response rule). So a reference cell is composed once, and once
per option of each axis with that option in place of the reference's; a cell is the reference
with each axis's part taken from the compose of its option there: 1 + 5 + 21 composes (and one
check, below) for the grid's 132 cells, 1 + 5 + 8 + 10 (and one) for the sensitivity sweep's 594.

Exact, and checked on every call rather than assumed:
- an axis's part is the set of top-level keys in which its options' composes differ from the
  reference's, compared unresolved (interpolations as written; they are resolved later in the
  assembled cell, so a reference from one part into another resolves in the cell's own context);
- when two axes' parts overlap (an option writing outside its own node, e.g. a `@package _global_`
  assistant setting `trial.*` beside the response rule), or the cell that differs from the
  reference on the most axes, composed whole, is not the one assembled (options that do not
  combine independently), or any compose fails, those cells are composed whole, one by one, as
  before — so an error still names the cell it comes from;
- a cell that repeats an override key (then the order matters), or whose options add or drop a
  top-level key, is composed whole.
Every cell comes back resolved, as a plain dict without the `hydra` node (vip.config.to_container):
what the preflight's validating and its handoff to the jobs (vip.composed_cells) both read.
"""
from __future__ import annotations

from typing import Callable, Sequence

from omegaconf import DictConfig, OmegaConf, open_dict

from vip.config import to_container

MIN_CELLS = 8  # fewer cells of one shape: composed whole (the parts would cost as much)
Composed = tuple  # (config, None) or (None, the one-line reason it does not compose)


def compose_cells(cells: Sequence[list[str]], compose_many: Callable[[list[list[str]]], list[Composed]]) -> list[Composed]:
    """Each cell as (its resolved config, None) — a plain dict without the hydra node
    (vip.config.to_container) — or (None, the one-line reason it does not compose), in order;
    `compose_many(cells)` composes whole cells as Hydra configs, with Hydra called once per
    option where the cells allow it (see the module docstring)."""
    out: list[Composed | None] = [None] * len(cells)
    whole: list[int] = []
    for shape in _shapes(cells):
        if len(shape) < MIN_CELLS or not _by_parts(cells, shape, compose_many, out):
            whole.extend(shape)
    for i, (cfg, msg) in zip(whole, compose_many([cells[i] for i in whole]) if whole else []):
        out[i] = (None if cfg is None else to_container(cfg), msg)
    return out  # type: ignore[return-value]


def _keyed(overrides: list[str]) -> dict[str, str] | None:
    """{key: override} of one cell, None when a key repeats (its order would matter)."""
    keyed = {o.split("=", 1)[0]: o for o in overrides}
    return keyed if len(keyed) == len(overrides) else None


def _shapes(cells: Sequence[list[str]]) -> list[list[int]]:
    """Indices of the cells by their override keys (in order); a repeated key is a shape alone."""
    shapes: dict[object, list[int]] = {}
    for i, overrides in enumerate(cells):
        keyed = _keyed(overrides)
        shapes.setdefault(tuple(keyed) if keyed is not None else ("whole", i), []).append(i)
    return list(shapes.values())


def _by_parts(cells, shape: list[int], compose_many, out: list) -> bool:
    """Fill `out` for the cells of one shape from their parts; False (nothing filled) when the
    parts do not combine exactly."""
    keyed = [_keyed(cells[i]) for i in shape]
    ref = keyed[0]
    axes = [k for k in ref if any(c[k] != ref[k] for c in keyed)]
    options = [(axis, value) for axis in axes
               for value in dict.fromkeys(c[axis] for c in keyed) if value != ref[axis]]
    # the cell that differs from the reference on the most axes: composed whole as a check
    check = max(range(len(shape)), key=lambda j: sum(keyed[j][a] != ref[a] for a in axes))
    with_option = [[value if k == axis else o for k, o in ref.items()] for axis, value in options]
    composed = compose_many([list(ref.values()), *with_option, cells[shape[check]]])
    if any(cfg is None for cfg, _ in composed):
        return False
    reference, whole_check = composed[0][0], composed[-1][0]
    base = _unresolved(reference)
    option_cfg = {opt: cfg for opt, (cfg, _) in zip(options, composed[1:-1])}
    written = {opt: _unresolved(cfg) for opt, cfg in option_cfg.items()}
    if any(list(w) != list(base) for w in written.values()):
        return False  # an option adds or drops a top-level key: the keys' order would differ
    parts = {axis: set() for axis in axes}
    for (axis, _), w in written.items():
        parts[axis] |= {k for k in base if w[k] != base[k]}
    claimed = [k for keys in parts.values() for k in keys]
    if len(claimed) != len(set(claimed)):
        return False
    # one working copy of the reference; each cell puts every axis's part in place (its option's,
    # or the reference's) and is read resolved before the next
    work = OmegaConf.masked_copy(reference, [k for k in reference.keys() if k != "hydra"])
    OmegaConf.set_struct(work, True)  # as Hydra's compose returns it
    resolved = []
    for j, c in enumerate(keyed):
        with open_dict(work):
            for axis in axes:
                source = reference if c[axis] == ref[axis] else option_cfg[(axis, c[axis])]
                for k in parts[axis]:
                    work[k] = source._get_node(k)  # the node as written: a top-level interpolation stays one
        if j == check and repr(_unresolved(work)) != repr(_unresolved(whole_check)):  # repr: the keys' order too
            return False
        resolved.append(to_container(work))
    for i, cfg in zip(shape, resolved):
        out[i] = (cfg, None)
    return True


def _unresolved(cfg: DictConfig) -> dict:
    return {k: OmegaConf.to_container(cfg[k], resolve=False) if OmegaConf.is_config(cfg[k]) else cfg[k]
            for k in cfg.keys() if k != "hydra"}
