"""Phase plots of trial logs (ω in deg/s against θ in deg), as in the paper's Fig. 2.

Destabilizing deflections are sky blue, anticipatory ones vermillion (the paper's cyan and red,
from the colour-blind-safe Okabe–Ito palette; classes from `vip.metrics`), every other step grey
and rasterized so that a cell of several 30-s trials stays a small, fast PNG.
Headless: the Agg backend is used and every figure is closed after saving.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from vip import figures  # noqa: E402
from vip.metrics import Definitions, anticipatory, destabilizing  # noqa: E402
from vip.sim.physics import PhysicsParams  # noqa: E402

COLOURS = {"other": figures.GREY, "destabilizing": figures.SKY_BLUE, "anticipatory": figures.VERMILLION}


def phase_plot(frame: pd.DataFrame, path, title: str | None = None,
               definitions: str | Definitions = "paper", crash_angle_deg: float = 60.0,
               max_other_points: int = 20000, physics: PhysicsParams = PhysicsParams()) -> Path:
    """Save a phase plot of every row of `frame` to `path` (PNG) and return the path.

    The classes are those of `definitions` (REF's destabilizing test reads `physics`).
    `max_other_points` caps the grey points (evenly subsampled) to keep large logs fast; the
    coloured classes are always drawn in full. Dashed vertical lines mark ±crash_angle_deg."""
    theta = frame["theta_deg"].to_numpy(float)
    omega = frame["omega_deg_s"].to_numpy(float)
    d = frame["d"].to_numpy(float)
    destab = destabilizing(theta, omega, d, definitions, physics)
    antic = anticipatory(theta, omega, d, definitions) & ~destab
    other = np.flatnonzero(~(destab | antic))
    if other.size > max_other_points:
        other = other[np.linspace(0, other.size - 1, max_other_points).astype(int)]

    fig, ax = plt.subplots(figsize=(6, 4.5))
    try:
        style = dict(linestyle="none", marker=".", markersize=2, rasterized=True)
        for name, idx in (("other", other), ("destabilizing", np.flatnonzero(destab)),
                          ("anticipatory", np.flatnonzero(antic))):
            if idx.size:  # empty classes get no legend entry (no stray coloured marker)
                label = name if name == "other" else f"{name} ({idx.size} steps)"
                ax.plot(theta[idx], omega[idx], color=COLOURS[name], label=label, **style)
        for x in (-crash_angle_deg, crash_angle_deg):
            ax.axvline(x, color="k", linestyle="--", linewidth=0.8)
        ax.axhline(0.0, color="k", linewidth=0.4)
        ax.axvline(0.0, color="k", linewidth=0.4)
        ax.set_xlim(-1.1 * crash_angle_deg, 1.1 * crash_angle_deg)
        ax.set_xlabel("angular position θ (deg)")
        ax.set_ylabel("angular velocity ω (deg/s)")
        if title:
            ax.set_title(title)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper right", fontsize=7, markerscale=4)
        fig.tight_layout()
    except BaseException:
        plt.close(fig)
        raise
    return figures.save(fig, path)
