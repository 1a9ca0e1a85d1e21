"""Names of the DL zoo's models and the commands that train them (shared by policies and training)."""
from __future__ import annotations

from vip.mlflow_names import Model

ARCHS = ("mlp", "rnn", "lstm", "gru")
SOURCES = ("mars", "vip")


def fmt_seconds(x: float) -> str:
    """0.2 → '0.2', 0.0 → '0', 0.30 → '0.3' (names and commands)."""
    s = f"{float(x):.3f}".rstrip("0").rstrip(".")
    return s or "0"


def registered_name(arch: str, subset: str, window_s: float, future_s: float = 0.0, source: str = "mars",
                    variant: str = "") -> str:
    """The registry name of a zoo model: `vip-dl-<arch>-<subset>-w<window>[f<future>]-<source>[-<variant>]`."""
    w = f"w{fmt_seconds(window_s)}" + (f"f{fmt_seconds(future_s)}" if future_s > 0 else "")
    name = f"{Model.DL}{arch}-{subset}-{w}-{source}"
    return f"{name}-{variant}" if variant else name


def parse_registered_name(name: str) -> dict | None:
    """Inverse of `registered_name` (None if the name is not a zoo name)."""
    import re

    m = re.fullmatch(re.escape(Model.DL) + r"(mlp|rnn|lstm|gru)-([a-z_]+)-w([0-9.]+)(?:f([0-9.]+))?-(mars|vip)(?:-([A-Za-z0-9_]+))?",
                     name)
    if not m:
        return None
    return {"arch": m[1], "subset": m[2], "window_s": float(m[3]), "future_s": float(m[4] or 0.0),
            "source": m[5], "variant": m[6] or ""}


def train_command(arch: str, subset: str, window_s: float, future_s: float = 0.0, source: str = "mars",
                  variant: str = "", seed: int | None = None, profile: str | None = None) -> str:
    """The exact command that trains (and registers) that model."""
    cmd = (f"python -m vip.train model=dl/{arch} model.subset={subset} "
           f"model.window_s={fmt_seconds(window_s)}")
    if future_s > 0:
        cmd += f" model.future_s={fmt_seconds(future_s)}"
    if source != "mars":
        cmd += f" model.source={source}"
    if variant:
        cmd += f" model.variant={variant}"
    if seed is not None:
        cmd += f" seed={seed}"
    if profile:
        cmd += f" profile={profile}"
    return cmd


def command_for(name: str) -> str | None:
    p = parse_registered_name(name)
    if p is None:
        return None
    return train_command(p["arch"], p["subset"], p["window_s"], p["future_s"], p["source"], p["variant"])
