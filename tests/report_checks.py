"""Checks that the files a report writes can go into a paper as they are (used by several tests)."""
from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

DELIMITER = re.compile(r"\s*:?-{3,}:?\s*")
LATEX = shutil.which("pdflatex")
# booktabs is in texlive-latex-recommended; a bare texlive-latex-base still compiles the tables
PREAMBLE = (r"\documentclass{article}\usepackage{graphicx}"
            r"\IfFileExists{booktabs.sty}{\usepackage{booktabs}}{\newcommand\toprule{\hline}"
            r"\newcommand\midrule{\hline}\newcommand\bottomrule{\hline}}")


def cells(line: str) -> list[str]:
    """The cells of a Markdown table row, split at the '|' that are not escaped."""
    s = line.strip()
    return re.split(r"(?<!\\)\|", s[1:-1])


def markdown_table_problems(text: str, name: str = "") -> list[str]:
    """Every way the Markdown tables in `text` are malformed: a row not closed by '|', a header
    without a delimiter row, or a row with another number of cells than the header."""
    out, lines, i = [], text.splitlines(), 0
    while i < len(lines):
        if not lines[i].lstrip().startswith("|"):
            i += 1
            continue
        block = []
        while i < len(lines) and lines[i].lstrip().startswith("|"):
            block.append(lines[i])
            i += 1
        where = f"{name}: table at {block[0][:60]!r}"
        if any(not row.rstrip().endswith("|") for row in block):
            out.append(f"{where}: a row does not end with '|'")
            continue
        if len(block) < 2 or not all(DELIMITER.fullmatch(c) for c in cells(block[1])):
            out.append(f"{where}: no delimiter row under the header")
            continue
        n = len(cells(block[0]))
        bad = [k for k, row in enumerate(block) if len(cells(row)) != n]
        if bad:
            out.append(f"{where}: rows {bad} do not have the header's {n} cells")
    return out


def compile_tex(paths: list[Path], workdir: Path) -> None:
    """pdflatex every .tex table inside a minimal document; skips where pdflatex is absent."""
    if LATEX is None:
        pytest.skip("pdflatex is not installed (apt-get install texlive-latex-base texlive-latex-recommended)")
    assert paths
    for k, path in enumerate(paths):
        doc = workdir / f"doc{k}.tex"
        doc.write_text(PREAMBLE + "\n\\begin{document}\n" + path.read_text() + "\n\\end{document}\n")
        r = subprocess.run([LATEX, "-interaction=nonstopmode", "-halt-on-error", doc.name], cwd=workdir,
                           capture_output=True, text=True, timeout=120)
        errors = [line for line in r.stdout.splitlines() if line.startswith("!")]
        assert r.returncode == 0 and (workdir / f"doc{k}.pdf").exists(), f"{path.name}: {errors or r.stdout[-1500:]}"
