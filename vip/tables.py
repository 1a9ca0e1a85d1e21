"""Plain-text table writers for reports (Markdown without extra dependencies, LaTeX booktabs)."""
from __future__ import annotations

import numpy as np
import pandas as pd


def _fmt(v, digits: int) -> str:
    if isinstance(v, (float, np.floating)):
        if np.isnan(v):
            return ""
        return f"{v:.0f}" if float(v).is_integer() and abs(v) < 1e9 else f"{v:.{digits}f}"
    return str(v)


def markdown(df: pd.DataFrame | None, digits: int = 2, index: bool = True) -> str:
    """A GitHub-flavoured Markdown table of df (MultiIndex columns joined by ' '; a '|' inside a
    cell is escaped, so μ|θ| stays one cell)."""
    if df is None or not len(df):
        return "_(no data)_"
    esc = lambda s: s.replace("|", r"\|")  # noqa: E731
    cols = [" ".join(map(str, c)) if isinstance(c, tuple) else str(c) for c in df.columns]
    head = ([str(df.index.name or "")] if index else []) + cols
    lines = ["| " + " | ".join(map(esc, head)) + " |", "|" + "|".join(["---"] * len(head)) + "|"]
    for idx, row in df.iterrows():
        lead = [str(idx)] if index else []
        lines.append("| " + " | ".join(map(esc, lead + [_fmt(v, digits) for v in row])) + " |")
    return "\n".join(lines)


def latex(df: pd.DataFrame, caption: str = "", digits: int = 2) -> str:
    """A booktabs LaTeX table of df (index included)."""
    esc = lambda s: str(s).replace("_", r"\_").replace("%", r"\%").replace("#", r"\#")  # noqa: E731
    cols = [" ".join(map(str, c)) if isinstance(c, tuple) else str(c) for c in df.columns]
    lines = [r"\begin{table}", r"\centering", r"\begin{tabular}{l" + "r" * len(cols) + "}", r"\toprule",
             " & ".join([esc(df.index.name or "")] + [esc(c) for c in cols]) + r" \\", r"\midrule"]
    for idx, row in df.iterrows():
        lines.append(" & ".join([esc(idx)] + [esc(_fmt(v, digits)) for v in row]) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}", rf"\caption{{{esc(caption)}}}", r"\end{table}", ""]
    return "\n".join(lines)
