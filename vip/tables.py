"""Plain-text table writers for reports (Markdown without extra dependencies, LaTeX booktabs).

Both take the same frames; a cell may hold "<br>" for a line break (Markdown renders it, LaTeX
gets a stacked cell). `tex_escape` is the one place text becomes LaTeX: every special character
is escaped and the unicode symbols the tables use (μ θ σ ω ° ± − † …) map to their math-mode or
text-mode commands, so a .tex file is ASCII and compiles under pdflatex without inputenc.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

BR = "<br>"
_TEXT = {
    "\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_", "{": r"\{",
    "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}", "\n": " ", "\u00a0": "~",
    "–": "--", "—": "---", "…": r"\ldots{}", "†": r"\dag{}", "‡": r"\ddag{}", "§": r"\S{}", "¶": r"\P{}",
    "‘": "`", "’": "'", "“": "``", "”": "''", "•": r"\textbullet{}",
}
# characters that only read right in math mode (in OT1 text `|` `<` `>` print as — ¡ ¿)
_MATH = {
    "|": "|", "<": "<", ">": ">", "−": "-", "±": r"\pm", "×": r"\times", "·": r"\cdot", "÷": r"\div",
    "°": r"^{\circ}", "²": r"^{2}", "³": r"^{3}", "≤": r"\leq", "≥": r"\geq", "≠": r"\neq", "≈": r"\approx",
    "∈": r"\in", "→": r"\rightarrow", "←": r"\leftarrow", "↔": r"\leftrightarrow", "∞": r"\infty",
    "√": r"\surd", "∑": r"\sum", "∆": r"\Delta", "µ": r"\mu",
    **{g: "\\" + name for g, name in zip(
        "αβγδεζηθικλμνξπρστυφχψωΓΔΘΛΞΠΣΥΦΨΩ",
        ["alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa", "lambda", "mu",
         "nu", "xi", "pi", "rho", "sigma", "tau", "upsilon", "phi", "chi", "psi", "omega", "Gamma", "Delta",
         "Theta", "Lambda", "Xi", "Pi", "Sigma", "Upsilon", "Phi", "Psi", "Omega"])},
}


def tex_escape(value) -> str:
    """`value` as LaTeX text: specials escaped, symbols and a number's minus sign in math mode
    (adjacent ones share one $…$: μ|θ| becomes $\\mu{}|{}\\theta{}|$). Other non-ASCII
    characters pass unchanged."""
    out, math = [], []
    text = str(value)
    for i, ch in enumerate(text):
        if ch in _MATH or (ch == "-" and _is_minus(text, i)):
            math.append(_MATH.get(ch, "-"))
            continue
        if math:
            out.append("$" + "{}".join(math) + "$")
            math = []
        out.append(_TEXT.get(ch, ch))
    if math:
        out.append("$" + "{}".join(math) + "$")
    return "".join(out)


def _is_minus(text: str, i: int) -> bool:
    """A '-' that signs a number ("-0.5", "(-3"), not one inside a word or a date."""
    return i + 1 < len(text) and text[i + 1].isdigit() and (i == 0 or not text[i - 1].isalnum())


def _fmt(v, digits: int) -> str:
    if isinstance(v, (float, np.floating)):
        if np.isnan(v):
            return ""
        return f"{v:.0f}" if float(v).is_integer() and abs(v) < 1e9 else f"{v:.{digits}f}"
    return str(v)


def _label(c) -> str:
    return " ".join(map(str, c)) if isinstance(c, tuple) else str(c)


def _md_cell(s: str) -> str:
    """One Markdown cell: '|' escaped, a newline as a line break (a raw one would end the row)."""
    return s.replace("|", r"\|").replace("\r\n", BR).replace("\n", BR)


def markdown(df: pd.DataFrame | None, digits: int = 2, index: bool = True) -> str:
    """A GitHub-flavoured Markdown table of df (MultiIndex columns joined by ' '; a '|' inside a
    cell is escaped, so μ|θ| stays one cell)."""
    if df is None or not len(df):
        return "_(no data)_"
    head = ([_label(df.index.name or "")] if index else []) + [_label(c) for c in df.columns]
    lines = ["| " + " | ".join(map(_md_cell, head)) + " |", "|" + "|".join(["---"] * len(head)) + "|"]
    for idx, row in df.iterrows():
        lead = [str(idx)] if index else []
        lines.append("| " + " | ".join(map(_md_cell, lead + [_fmt(v, digits) for v in row])) + " |")
    return "\n".join(lines)


def _tex_cell(s: str, align: str) -> str:
    parts = str(s).split(BR)
    if len(parts) == 1:
        return tex_escape(s)
    return rf"\begin{{tabular}}[c]{{@{{}}{align}@{{}}}}" + r" \\ ".join(map(tex_escape, parts)) + r"\end{tabular}"


def _width(texts) -> int:
    """The widest line of a column, in characters (a stacked cell counts its longest line)."""
    return max((len(part) for t in texts for part in str(t).split(BR)), default=0)


def latex(df: pd.DataFrame, caption: str = "", digits: int = 2, align: str = "r", max_chars: int = 90) -> str:
    """A booktabs LaTeX table of df (index included, value columns aligned `align`). A table
    wider than `max_chars` characters (about a text width of 10-pt type) is scaled to the line
    width with graphicx, so it never runs off the page."""
    cols = [_label(c) for c in df.columns]
    body = [[str(idx)] + [_fmt(v, digits) for v in row] for idx, row in df.iterrows()]
    head = [_label(df.index.name or "")] + cols
    wide = sum(_width(col) + 2 for col in zip(head, *body)) > max_chars
    lines = [r"% needs \usepackage{booktabs}" + (r" and \usepackage{graphicx}" if wide else ""),
             r"\begin{table}", r"\centering"]
    if wide:
        lines.append(r"\resizebox{\linewidth}{!}{%")
    lines += [r"\begin{tabular}{l" + align * len(cols) + "}", r"\toprule",
              " & ".join([tex_escape(head[0])] + [_tex_cell(c, align) for c in cols]) + r" \\", r"\midrule"]
    for cells in body:
        lines.append(" & ".join([_tex_cell(cells[0], "l")] + [_tex_cell(c, align) for c in cells[1:]]) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}" + ("}" if wide else ""), rf"\caption{{{tex_escape(caption)}}}",
              r"\end{table}", ""]
    return "\n".join(lines)
