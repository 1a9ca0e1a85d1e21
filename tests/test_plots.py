"""Phase plot: writes a PNG, colours the deflection classes and leaks no figures."""
from __future__ import annotations

import matplotlib
import matplotlib.image as mpimg
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from vip import figures
from vip.plots import phase_plot


def frame_of(theta, omega, d) -> pd.DataFrame:
    n = len(theta)
    return pd.DataFrame({"trial": 0, "step": np.arange(n), "theta_deg": theta, "omega_deg_s": omega, "d": d})


def pixel_counts(path) -> dict[str, int]:
    """Pixels of the paper's red and cyan, drawn as Okabe–Ito vermillion and sky blue."""
    img = mpimg.imread(path)[..., :3]
    near = lambda hex_: (np.abs(img - np.array(matplotlib.colors.to_rgb(hex_))) < 0.04).all(axis=-1)  # noqa: E731
    return {"red": int(near(figures.VERMILLION).sum()), "cyan": int(near(figures.SKY_BLUE).sum())}


def test_writes_png(tmp_path):
    rng = np.random.default_rng(0)
    f = frame_of(rng.normal(0, 20, 500), rng.normal(0, 60, 500), rng.uniform(-1, 1, 500))
    out = phase_plot(f, tmp_path / "phase.png", title="cell")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert plt.get_fignums() == []
    assert figures.problems(out) == []


def test_destabilizing_cyan_anticipatory_red(tmp_path):
    n = 300
    theta = np.linspace(5, 50, n)
    destab_only = phase_plot(frame_of(theta, theta, np.full(n, 0.5)), tmp_path / "destab.png")
    antic_only = phase_plot(frame_of(theta, -theta, np.full(n, 0.5)), tmp_path / "antic.png")
    corrective = phase_plot(frame_of(theta, theta, np.full(n, -0.5)), tmp_path / "other.png")
    c_destab, c_antic, c_other = (pixel_counts(p) for p in (destab_only, antic_only, corrective))
    assert c_destab["cyan"] > 100 and c_destab["red"] == 0
    assert c_antic["red"] > 100 and c_antic["cyan"] == 0
    assert c_other["red"] == 0 and c_other["cyan"] == 0


def test_a_cell_of_18000_points_makes_one_png_and_no_open_figure(tmp_path):
    """A 3 × 30-s cell at 200 Hz (how fast: benchmarks/analysis.py)."""
    rng = np.random.default_rng(1)
    n = 18000
    f = frame_of(rng.normal(0, 20, n), rng.normal(0, 60, n), rng.uniform(-1, 1, n))
    out = phase_plot(f, tmp_path / "big.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    c = pixel_counts(out)
    assert c["cyan"] > 100 and c["red"] > 100
    assert plt.get_fignums() == []
