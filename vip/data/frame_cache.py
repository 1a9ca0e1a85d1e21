"""On-disk cache of parsed data files: a large MARS or VIP file parsed once per machine, not once
per process.

Why: `make reproduce` reads the 0.96-GB synthetic MARS file seven times (each DL-zoo worker, the
crash predictor, the expert demonstrations of SAC-AIRL and both BC assistants, the pilot
selection's assistant instance) and the VIP file three times (the VIP twins), and parsing and
validating the MARS file costs ~10 s of one idle core each time; reading the parsed frame back
costs ~0.3 s.

The key is a SHA-256 of everything the parsed frame depends on: the data file's and the
proficiency file's resolved paths, sizes and modification times (`file_stamp`: a file written
again is parsed again), the format asked for, the source of the parser (vip.data.loaders, schema
and this module: any edit invalidates every entry) and the versions of pandas and pyarrow. An
entry is a Feather (Arrow IPC) file, never a pickle, written to a temporary name and renamed, so
a reader sees a whole file or none; an entry that cannot be read is parsed again. Writing an
entry deletes the older entries of the same file read the same way, so regenerated data does not
pile up.
Files smaller than `MIN_BYTES` parse faster than the cache pays and are never cached.

Where: `$VIP_FRAME_CACHE` if set (`off` turns the cache off), else `$XDG_CACHE_HOME/vip/frames`
(default `~/.cache/vip/frames`).
"""
from __future__ import annotations

import hashlib
import os
import tempfile
from functools import cache
from pathlib import Path
from typing import Callable

import pandas as pd

from vip.user_cache import user_cache_dir

CACHE_ENV = "VIP_FRAME_CACHE"
MIN_BYTES = 8 << 20  # below this a parse takes well under a second


def cache_dir() -> Path | None:
    """The cache's directory, or None when `$VIP_FRAME_CACHE` is `off`."""
    return user_cache_dir(CACHE_ENV, "frames")


def file_stamp(path) -> list[int]:
    """[size in bytes, modification time in ns] of a file: what says it was written again."""
    st = Path(path).stat()
    return [st.st_size, st.st_mtime_ns]


@cache
def _code_fingerprint() -> bytes:
    """The parser's sources and the frame libraries' versions (once per process)."""
    import pyarrow

    h = hashlib.sha256()
    here = Path(__file__).resolve().parent
    for name in ("loaders.py", "schema.py", "frame_cache.py"):
        h.update(name.encode())
        h.update((here / name).read_bytes())
    h.update(f"pandas {pd.__version__} pyarrow {pyarrow.__version__}".encode())
    return h.digest()


def _entry(path: Path, fmt: str, proficiency_path: Path | None) -> tuple[str, str]:
    """(prefix shared by every entry of this file read this way, the entry's file name)."""
    prefix = hashlib.sha256(repr((str(path), fmt, str(proficiency_path))).encode()).hexdigest()[:16]
    h = hashlib.sha256(_code_fingerprint())
    h.update(repr((prefix, file_stamp(path))).encode())
    if proficiency_path is not None:
        h.update(repr(file_stamp(proficiency_path)).encode())
    return prefix, f"{prefix}-{h.hexdigest()[:32]}.feather"


def cached_parse(path, fmt: str, proficiency_path, parse: Callable[[], pd.DataFrame]) -> pd.DataFrame:
    """`parse()`'s frame of `path`, read from the cache when an entry with the same key exists,
    else parsed and stored. `parse` raises as it would without the cache (nothing is stored then)."""
    root = cache_dir()
    path = Path(path).resolve()
    if root is None or path.stat().st_size < MIN_BYTES:
        return parse()
    prof = Path(proficiency_path).resolve() if proficiency_path is not None else None
    prefix, name = _entry(path, fmt, prof)
    target = root / name
    if target.is_file():
        try:
            return pd.read_feather(target)
        except Exception:  # a damaged entry (disk full, another version's writer): parse again
            pass
    frame = parse()
    try:
        root.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=root, prefix=".tmp-", suffix=".feather")
        os.close(fd)
        try:
            frame.to_feather(tmp)
            os.replace(tmp, target)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
        for old in root.glob(f"{prefix}-*.feather"):
            if old.name != name:
                old.unlink(missing_ok=True)
    except OSError:  # a read-only or full cache costs speed, never the load
        pass
    return frame
