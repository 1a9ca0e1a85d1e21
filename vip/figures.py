"""How every figure of the reports is styled and saved, so a paper can take them as they are.

One resolution (`DPI`), one colour-blind-safe palette (Okabe & Ito, 2008) and, past its eight
colours, line styles and markers (`series_styles`), so series stay distinct in print and for
readers with a colour-vision deficiency. `save` records each axis label in the PNG's text
chunks (key `vip:axes`), so a written figure can be checked for units without redrawing it
(`problems`).
"""
from __future__ import annotations

import json
import re
from itertools import product
from pathlib import Path

DPI = 200
# Okabe–Ito, yellow last: it is the faintest on white, so only an eighth series gets it
OKABE_ITO = ["#000000", "#E69F00", "#56B4E9", "#009E73", "#0072B2", "#D55E00", "#CC79A7", "#F0E442"]
SKY_BLUE, VERMILLION, BLUISH_GREEN, ORANGE = "#56B4E9", "#D55E00", "#009E73", "#E69F00"
GREY = "0.6"
LINESTYLES = ["-", "--", ":", "-."]
MARKERS = ["o", "s", "^", "D", "v", "P", "X", "*"]
AXES_KEY = "vip:axes"
# axes whose ticks are names, not quantities: no unit to give
CATEGORICAL = {"pilot", "assistant", "metric", "assistant / pilot"}
UNIT = re.compile(r"\(([^()]+)\)")


def series_styles(n: int) -> list[dict]:
    """n distinct (colour, line style, marker) styles: the eight Okabe–Ito colours first, then
    the same colours with the next line style and marker (32 before any repeats)."""
    combos = [(c, ls, MARKERS[i % len(MARKERS)]) for i, (ls, c) in enumerate(product(LINESTYLES, OKABE_ITO))]
    return [dict(zip(("color", "linestyle", "marker"), combos[i % len(combos)])) for i in range(n)]


def _ticks_shown(axis) -> bool:
    return any(t.get_visible() and t.get_text().strip() for t in axis.get_ticklabels())


def axis_labels(fig) -> list[dict]:
    """Per axes: its x and y label and whether that axis shows tick labels (asking for them
    places the ticks; no draw needed)."""
    return [{"x": ax.get_xlabel(), "y": ax.get_ylabel(), "x_ticks": _ticks_shown(ax.xaxis),
             "y_ticks": _ticks_shown(ax.yaxis)} for ax in fig.axes if ax.get_visible()]


def save(fig, path, dpi: int = DPI) -> Path:
    """Save `fig` as a PNG at `dpi` with its axis labels in the metadata, and close it."""
    import matplotlib.pyplot as plt

    path = Path(path)
    try:
        meta = {AXES_KEY: json.dumps(axis_labels(fig), ensure_ascii=False)}
        fig.savefig(path, dpi=dpi, format="png", metadata=meta)
    finally:
        plt.close(fig)
    return path


def problems(path, min_dpi: int = DPI) -> list[str]:
    """What keeps a written PNG from going into a paper as it is: a resolution below `min_dpi`,
    an axis with tick labels but no label, or a quantity's label without a unit in parentheses."""
    from PIL import Image

    with Image.open(path) as img:
        dpi = img.info.get("dpi", (0, 0))
        axes = json.loads(img.info.get(AXES_KEY, "null") or "null")
    out = []
    if min(round(float(d)) for d in dpi) < min_dpi:
        out.append(f"{Path(path).name}: {dpi[0]:.0f} dpi < {min_dpi}")
    if axes is None:
        return out + [f"{Path(path).name}: no axis labels recorded (not saved by vip.figures.save)"]
    for i, ax in enumerate(axes):
        for side in ("x", "y"):
            label = ax[side].strip()
            if not ax[f"{side}_ticks"]:
                continue
            if not label:
                out.append(f"{Path(path).name}: axes {i}: the {side} axis has ticks but no label")
            elif label not in CATEGORICAL and not UNIT.search(label):
                out.append(f"{Path(path).name}: axes {i}: {side} label {label!r} gives no unit in parentheses")
    return out
