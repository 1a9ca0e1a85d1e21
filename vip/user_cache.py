"""Where vip keeps its per-machine caches (exported ONNX graphs, parsed data files).

Why one place: each cache answers to its own environment variable (a folder, or `off`) and
otherwise lives under the XDG cache home, and the rule is the same for all of them.
"""
from __future__ import annotations

import os
from pathlib import Path


def user_cache_dir(env: str, name: str) -> Path | None:
    """`$<env>` if set, None if it is `off`, else `$XDG_CACHE_HOME/vip/<name>` (default
    `~/.cache/vip/<name>`)."""
    value = os.environ.get(env, "")
    if value == "off":
        return None
    if value:
        return Path(value)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "vip" / name
