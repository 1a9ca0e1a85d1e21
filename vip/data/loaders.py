"""Read (and write back) the human-performance files as one tidy frame, validating as we go.

Tidy frame, one row per logged sample, at the file's own rate (50 Hz MARS, 200 Hz VIP):
    subject (category, `co_P13` / `S26`), day (int8; 1 for VIP), trial (int16), trial_key
    (category, the file's peopleTrialKey), phase (int8: 1 reset, 3 balancing, 4 crash), t_s,
    theta_rad, omega_rad_s, d (VIP sign: positive d increases ω), and `proficiency` (category)
    when a proficiency file is given.

Files are streamed with pyarrow in blocks (a 9.7-M-row MARS file never exists as one Python
object per cell), so memory is about that of the tidy frame. Every problem raises `DataError`
with one line naming the file, the row (1-based line number in the file, header = line 1) and
the column, so a bad real file is fixed in one look. Row numbers are counted in the file itself
(`_file_line`), only once a problem is found: pyarrow skips empty lines and reports neither the
row of a value it cannot parse nor that of a row with the wrong number of fields.
"""
from __future__ import annotations

import csv
import io
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pacompute
import pyarrow.csv as pacsv

from vip.data import frame_cache, schema

BLOCK_BYTES = 16 << 20


class DataError(ValueError):
    """A data file violates its contract; the message is one line: file, row, column, problem."""

    def __init__(self, path, row: int | None, column: str | None, problem: str):
        where = f"{path}: row {row}" if row is not None else f"{path}"
        if column is not None:
            where += f", column {column}"
        super().__init__(f"{where}: {problem}")
        self.path, self.row, self.column = str(path), row, column


def read_header(path) -> list[str]:
    with open(path, "r", newline="") as fh:
        line = fh.readline()
    return [c.strip().strip('"') for c in line.rstrip("\r\n").split(",")] if line else []


def detect_format(path) -> schema.FileFormat:
    """MARS degrees file if it has currentPosRoll, else the radians layout (MARS sign)."""
    header = read_header(path)
    return schema.MARS if "currentPosRoll" in header else schema.MARS_RADIANS


def _check_columns(path, fmt: schema.FileFormat, header: list[str]) -> None:
    for col in fmt.columns:
        if col not in header:
            raise DataError(path, 1, col, f"missing column (expected {', '.join(fmt.columns)})")


def _file_line(path, index: int) -> int:
    """1-based file line of data row `index` (0-based, as pyarrow counts: empty lines skipped)."""
    seen = -1
    with open(path, "rb") as fh:
        fh.readline()  # header
        for line_no, line in enumerate(fh, start=2):
            if line.rstrip(b"\r\n"):
                seen += 1
                if seen == index:
                    return line_no
    return line_no + 1 if seen >= 0 else 2


_NULLS = frozenset(pacsv.ConvertOptions().null_values)


def _is_number(s: str) -> bool:
    if "_" in s or s != s.strip():
        return False
    try:
        float(s)
    except ValueError:
        return False
    return True


def _first_bad_row(path, fmt: schema.FileFormat, start: int) -> DataError | None:
    """Slow path, only after pyarrow refused a block: the first row from data row `start` on with
    the wrong number of fields, a non-numeric value or a missing one in a numeric column."""
    header = read_header(path)
    numeric = [(header.index(c), c) for c in fmt.numeric_columns]
    with open(path, "r", newline="") as fh:
        fh.readline()
        line_no, index = 1, -1
        for raw in fh:
            line_no += 1
            if not raw.rstrip("\r\n"):
                continue
            index += 1
            if index < start:
                continue
            fields = next(csv.reader(io.StringIO(raw)), [])
            if len(fields) != len(header):
                return DataError(path, line_no, None, f"expected {len(header)} fields, got {len(fields)}")
            for i, col in numeric:
                v = fields[i]
                if v in _NULLS:
                    return DataError(path, line_no, col, "missing value (NaN or empty)")
                if not _is_number(v):
                    return DataError(path, line_no, col, f"non-numeric value {v!r}")
    return None


def _blocks(path, fmt: schema.FileFormat):
    types = {c: pa.float64() for c in fmt.numeric_columns}
    types.update({"peopleName": pa.string(), "peopleTrialKey": pa.string()})
    rows = 0
    try:
        reader = pacsv.open_csv(
            path,
            read_options=pacsv.ReadOptions(block_size=BLOCK_BYTES),
            convert_options=pacsv.ConvertOptions(column_types=types, include_columns=list(fmt.columns),
                                                 strings_can_be_null=True),
        )
        while True:
            try:
                batch = reader.read_next_batch()
            except StopIteration:
                return
            rows += batch.num_rows
            yield batch
    except pa.ArrowInvalid as err:
        bad = _first_bad_row(path, fmt, rows) or _first_bad_row(path, fmt, 0)
        if bad is not None:
            raise bad from None
        raise DataError(path, None, None, f"unreadable CSV ({str(err).splitlines()[0]})") from None


class _NameParser:
    """Per-format parsing of peopleName / peopleTrialKey into (subject, day) and trial, cached
    per distinct string (a file has ~1000 distinct keys and millions of rows)."""

    def __init__(self, path, fmt: schema.FileFormat):
        self.path, self.fmt = path, fmt
        self.names: dict[str, tuple[str, int]] = {}
        self.trials: dict[str, int] = {}

    def name(self, s: str | None, index: int) -> tuple[str, int]:
        """`index`: the data row (0-based) of the string's first use, for an error's row."""
        if s in self.names:
            return self.names[s]
        if s is None or s == "":
            raise DataError(self.path, _file_line(self.path, index), "peopleName", "empty value")
        if self.fmt is schema.VIP:
            out = (s.rstrip("/"), 1)
        else:
            parsed = schema.parse_mars_name(s)
            if parsed is None:
                raise DataError(self.path, _file_line(self.path, index), "peopleName",
                                f"{s!r} is not '<day>_<id>' (e.g. 1_co_P13 or 2_rf_P8/)")
            out = parsed
        self.names[s] = out
        return out

    def trial(self, s: str | None, index: int) -> int:
        if s in self.trials:
            return self.trials[s]
        if s is None or s == "":
            raise DataError(self.path, _file_line(self.path, index), "peopleTrialKey", "empty value")
        t = schema.parse_vip_trial(s) if self.fmt is schema.VIP else schema.parse_mars_trial(s)
        if t is None:
            raise DataError(self.path, _file_line(self.path, index), "peopleTrialKey",
                            f"{s!r} has no trial number")
        self.trials[s] = t
        return t


def _codes(arr: pa.ChunkedArray | pa.Array):
    """Dictionary-encode a string column: (codes, unique values)."""
    enc = pacompute.dictionary_encode(arr, null_encoding="encode")  # an empty cell is a value (None)
    if isinstance(enc, pa.ChunkedArray):
        enc = enc.combine_chunks()
    return enc.indices.to_numpy(zero_copy_only=False), enc.dictionary.to_pylist()


def load(path, fmt: str | schema.FileFormat | None = None, proficiency_path=None) -> pd.DataFrame:
    """Read a MARS (degrees or radians) or VIP file into the tidy frame (see module docstring);
    a large file parsed before, unchanged, is read back from `vip.data.frame_cache`.

    fmt: "mars", "mars_radians", "vip" or None (MARS, degrees or radians by the header)."""
    path = Path(path)
    if not path.exists():
        raise DataError(path, None, None, "file not found")
    if isinstance(fmt, str):
        fmt = schema.FORMATS[fmt]
    fmt = fmt or detect_format(path)
    return frame_cache.cached_parse(path, fmt.name, proficiency_path,
                                    lambda: _parse(path, fmt, proficiency_path))


def _parse(path: Path, fmt: schema.FileFormat, proficiency_path) -> pd.DataFrame:
    """The tidy frame of `path`, validated row by row (DataError on the first problem)."""
    _check_columns(path, fmt, read_header(path))
    names = _NameParser(path, fmt)
    parts, offset = [], 0
    last_key, last_t = None, -np.inf
    scale = np.pi / 180.0 if fmt.degrees else 1.0
    for batch in _blocks(path, fmt):
        n = batch.num_rows
        if n == 0:
            continue
        num = {c: batch.column(c).to_numpy(zero_copy_only=False).astype(float)
               for c in fmt.numeric_columns}
        for c in fmt.numeric_columns:
            bad = np.flatnonzero(np.isnan(num[c]))
            if bad.size:
                raise DataError(path, _file_line(path, offset + int(bad[0])), c, "missing value (NaN or empty)")
        phase = num["trialPhase"]
        bad = np.flatnonzero(~np.isin(phase, schema.PHASES))
        if bad.size:
            raise DataError(path, _file_line(path, offset + int(bad[0])), "trialPhase",
                            f"unknown trialPhase {phase[bad[0]]:g} (expected 1, 3 or 4)")
        name_codes, name_vals = _codes(batch.column("peopleName"))
        key_codes, key_vals = _codes(batch.column("peopleTrialKey"))
        first_row = {}
        for arr, col in ((name_codes, "peopleName"), (key_codes, "peopleTrialKey")):
            u, idx = np.unique(arr, return_index=True)
            first_row[col] = dict(zip(u.tolist(), (offset + idx).tolist()))
        parsed = [names.name(v, first_row["peopleName"].get(i, offset)) for i, v in enumerate(name_vals)]
        trials = np.array([names.trial(v, first_row["peopleTrialKey"].get(i, offset))
                           for i, v in enumerate(key_vals)], dtype=np.int16)
        keys = np.asarray(key_vals, dtype=object)[key_codes]
        t = num["seconds"]
        same = np.empty(n, dtype=bool)
        same[0] = keys[0] == last_key
        same[1:] = key_codes[1:] == key_codes[:-1]
        prev_t = np.empty(n)
        prev_t[0] = last_t
        prev_t[1:] = t[:-1]
        back = np.flatnonzero(same & (t < prev_t))
        if back.size:
            i = int(back[0])
            raise DataError(path, _file_line(path, offset + i), "seconds",
                            f"time goes backwards inside trial {keys[i]} ({prev_t[i]:g} -> {t[i]:g})")
        last_key, last_t = keys[-1], t[-1]
        subj = np.asarray([p[0] for p in parsed], dtype=object)[name_codes]
        day = np.asarray([p[1] for p in parsed], dtype=np.int8)[name_codes]
        parts.append(pd.DataFrame({
            "subject": subj, "day": day, "trial": trials[key_codes], "trial_key": keys,
            "phase": phase.astype(np.int8), "t_s": t,
            "theta_rad": num[fmt.theta_col] * scale if fmt.degrees else num[fmt.theta_col],
            "omega_rad_s": num[fmt.omega_col] * scale if fmt.degrees else num[fmt.omega_col],
            "d": fmt.joystick_sign * num["joystickX"],
        }))
        offset += n
    if not parts:
        raise DataError(path, 2, None, "no data rows")
    frame = pd.concat(parts, ignore_index=True)
    frame["subject"] = frame["subject"].astype("category")
    frame["trial_key"] = frame["trial_key"].astype("category")
    if proficiency_path is not None:
        frame = attach_proficiency(frame, proficiency_path, path)
    return frame


def load_proficiency(path) -> pd.Series:
    """`ppt_id, overall_proficiency` → Series indexed by ppt_id with values Good / Medium / Bad."""
    path = Path(path)
    if not path.exists():
        raise DataError(path, None, None, "file not found")
    header = read_header(path)
    for col in schema.PROFICIENCY_COLUMNS:
        if col not in header:
            raise DataError(path, 1, col, "missing column (expected ppt_id, overall_proficiency)")
    df = pd.read_csv(path, dtype=str, keep_default_na=False)
    for i, (pid, level) in enumerate(zip(df["ppt_id"], df["overall_proficiency"])):
        if not pid.strip():
            raise DataError(path, i + 2, "ppt_id", "empty value")
        if level.strip() not in schema.PROFICIENCY_LEVELS:
            raise DataError(path, i + 2, "overall_proficiency",
                            f"unknown level {level!r} (expected Good, Medium or Bad)")
    return pd.Series(df["overall_proficiency"].str.strip().to_numpy(),
                     index=df["ppt_id"].str.strip().to_numpy(), name="proficiency")


def attach_proficiency(frame: pd.DataFrame, proficiency_path, data_path) -> pd.DataFrame:
    """Add the `proficiency` column; a subject absent from the file is an error at its first row."""
    levels = load_proficiency(proficiency_path)
    subjects = frame["subject"].cat.categories
    missing = [s for s in subjects if s not in levels.index]
    if missing:
        s = missing[0]
        row = _file_line(data_path, int(np.flatnonzero((frame["subject"] == s).to_numpy())[0]))
        raise DataError(data_path, row, "peopleName",
                        f"subject {s} is not in proficiency file {proficiency_path}")
    frame = frame.copy()
    frame["proficiency"] = pd.Categorical(
        frame["subject"].map(levels).astype(str), categories=list(schema.PROFICIENCY_LEVELS))
    return frame


# ---------------------------------------------------------------------------------------------
# Writing

def to_table(frame: pd.DataFrame, fmt: str | schema.FileFormat) -> pa.Table:
    """Tidy frame → an Arrow table with exactly the format's columns, in its units and sign."""
    fmt = schema.FORMATS[fmt] if isinstance(fmt, str) else fmt
    theta = frame["theta_rad"].to_numpy(float)
    omega = frame["omega_rad_s"].to_numpy(float)
    keys = frame["trial_key"].astype(str).to_numpy()
    if fmt is schema.VIP:
        names = frame["subject"].astype(str).to_numpy()
    else:
        names = pd.Series(keys).str.slice(0, 8).to_numpy()
    cols = {"seconds": frame["t_s"].to_numpy(float),
            "trialPhase": frame["phase"].to_numpy(np.int8)}
    if fmt.degrees:
        cols[fmt.theta_col] = np.degrees(theta)
        cols[fmt.omega_col] = np.degrees(omega)
        cols["calculated_vel"] = calculated_velocity(cols["seconds"], cols[fmt.theta_col], keys)
    else:
        cols[fmt.theta_col] = theta
        cols[fmt.omega_col] = omega
    cols["joystickX"] = fmt.joystick_sign * frame["d"].to_numpy(float) + 0.0
    cols["peopleName"] = names
    cols["peopleTrialKey"] = keys
    return pa.table({c: cols[c] for c in fmt.columns})


def calculated_velocity(t_s: np.ndarray, pos: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """Backward difference of position over time inside each trial (0 at a trial's first row
    and where time does not advance), standing in for the device's own `calculated_vel`."""
    out = np.zeros_like(pos)
    if pos.size > 1:
        dt = np.diff(t_s)
        ok = (keys[1:] == keys[:-1]) & (dt > 0)
        out[1:][ok] = np.diff(pos)[ok] / dt[ok]
    return out


class CsvWriter:
    """Stream tables to `path` through a temporary file renamed at `close()`, so a file that
    exists under its final name is always complete."""

    def __init__(self, path, fmt: str | schema.FileFormat):
        self.fmt = schema.FORMATS[fmt] if isinstance(fmt, str) else fmt
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        self._fh = open(self.tmp, "wb")
        self._fh.write((",".join(self.fmt.columns) + "\n").encode())
        self._opts = pacsv.WriteOptions(include_header=False, quoting_style="none")

    def write(self, table: pa.Table) -> None:
        pacsv.write_csv(table, self._fh, self._opts)

    def close(self) -> Path:
        self._fh.close()
        os.replace(self.tmp, self.path)
        return self.path

    def abort(self) -> None:
        self._fh.close()
        self.tmp.unlink(missing_ok=True)


def write(frame: pd.DataFrame, path, fmt: str | schema.FileFormat) -> Path:
    """Write a tidy frame back as a file of format `fmt` ("mars", "mars_radians", "vip")."""
    w = CsvWriter(path, fmt)
    try:
        w.write(to_table(frame, w.fmt))
    except BaseException:
        w.abort()
        raise
    return w.close()


def write_proficiency(levels: dict[str, str], path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    pd.DataFrame({"ppt_id": list(levels), "overall_proficiency": list(levels.values())}).to_csv(tmp, index=False)
    os.replace(tmp, path)
    return path
