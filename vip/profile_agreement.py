"""Does the quick profile tell the paper profile's story? Sign agreement of two grids' Table 3.

Why: the quick profile's models are trained on minutes of compute so that a newcomer can run the
whole study; they are only useful if their answer — does an assistant add or remove crashes for a
pilot — is the one the study's budgets give. Two reports' `table3_long.csv` (one row per pilot ×
assistant × metric, `diff` = assisted − solo) are matched cell by cell; a cell agrees when the two
differences have the same sign (np.sign: two exact zeros agree). Cells present in only one report
are counted and left out. `vip.report compare_to=<other reports dir>` writes the result.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

KEYS = ["pilot", "assistant", "metric"]


def read_table3(reports_dir: str | Path) -> pd.DataFrame:
    """A report's table3_long.csv, or a one-line error naming the file."""
    path = Path(reports_dir) / "table3_long.csv"
    if not path.is_file():
        raise FileNotFoundError(f"compare_to={str(reports_dir)!r}: {path} not found (run vip.report on that store first)")
    t = pd.read_csv(path)
    missing = [c for c in [*KEYS, "diff", "n"] if c not in t.columns]
    if missing:
        raise ValueError(f"{path}: missing column(s) {', '.join(missing)}: expected a vip.report table3_long.csv")
    return t


def cells(a: pd.DataFrame, b: pd.DataFrame) -> pd.DataFrame:
    """The cells of both tables with their two differences and whether the signs agree."""
    m = a[[*KEYS, "diff", "n"]].merge(b[[*KEYS, "diff", "n"]], on=KEYS, suffixes=("_a", "_b"))
    m["agree"] = np.sign(m["diff_a"]) == np.sign(m["diff_b"])
    return m


def summary(m: pd.DataFrame) -> pd.DataFrame:
    """Per metric (and all metrics): cells, agreeing cells, share."""
    rows = [{"metric": met, "cells": len(g), "agree": int(g["agree"].sum())} for met, g in m.groupby("metric", sort=False)]
    rows.append({"metric": "all", "cells": len(m), "agree": int(m["agree"].sum())})
    out = pd.DataFrame(rows)
    out["share"] = out["agree"] / out["cells"].where(out["cells"] > 0)
    return out


def by_assistant(m: pd.DataFrame, metric: str = "crashes") -> pd.DataFrame:
    g = m[m["metric"] == metric].groupby("assistant")["agree"]
    return pd.DataFrame({"cells": g.size(), "agree": g.sum().astype(int)}).reset_index()


def write(a_dir: str | Path, b_dir: str | Path, out_dir: str | Path, labels=("this store", "other")) -> Path:
    """profile_agreement.md/.csv in out_dir, comparing report a (this one) with report b."""
    a, b = read_table3(a_dir), read_table3(b_dir)
    m = cells(a, b)
    only = len(a.merge(b[KEYS], on=KEYS, how="left", indicator=True).query("_merge == 'left_only'"))
    s = summary(m)
    out = Path(out_dir)
    m.to_csv(out / "profile_agreement_cells.csv", index=False)
    s.to_csv(out / "profile_agreement.csv", index=False)
    n_a = sorted(set(m["n_a"].astype(int)))
    n_b = sorted(set(m["n_b"].astype(int)))
    lines = [f"# Sign agreement: {labels[0]} vs {labels[1]}", "",
             f"Cells of Table 3 (pilot × assistant × metric) whose difference assisted − solo has the same sign "
             f"in both reports; trials per cell {', '.join(map(str, n_a))} ({labels[0]}) and "
             f"{', '.join(map(str, n_b))} ({labels[1]}). {only} cell(s) of {labels[0]} have no match and are left out.",
             "", "| metric | cells | same sign | share |", "|---|---|---|---|"]
    for r in s.itertuples():
        lines.append(f"| {r.metric} | {r.cells} | {r.agree} | {r.share:.0%} |")
    lines += ["", "Crash cells per assistant:", "", "| assistant | cells | same sign |", "|---|---|---|"]
    for r in by_assistant(m).itertuples():
        lines.append(f"| {r.assistant} | {r.cells} | {r.agree} |")
    path = out / "profile_agreement.md"
    path.write_text("\n".join(lines) + "\n")
    return path
