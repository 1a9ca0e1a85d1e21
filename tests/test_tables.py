"""Report tables: Markdown that stays one cell per value, LaTeX that compiles wherever pdflatex runs."""
import pandas as pd
import pytest

from tests.report_checks import compile_tex, markdown_table_problems
from vip.tables import _MATH, _TEXT, latex, markdown, tex_escape


@pytest.mark.parametrize("text, tex", [
    ("μ|θ| (°)", r"$\mu{}|{}\theta{}|$ ($^{\circ}$)"),
    ("σ(θ) (°)", r"$\sigma$($\theta$) ($^{\circ}$)"),
    ("RMS ω (°/s)", r"RMS $\omega$ ($^{\circ}$/s)"),
    ("% destab. & 5 $ #1 a_b {x} ~ ^ \\", r"\% destab. \& 5 \$ \#1 a\_b \{x\} \textasciitilde{} \textasciicircum{} "
                                          r"\textbackslash{}"),
    ("p < 0.05; † failed", r"p $<$ 0.05; \dag{} failed"),
    ("-25 / 3 / -0.5", r"$-$25 / 3 / $-$0.5"),         # a number's minus, not a hyphen
    ("lstm_g_0.3f0.1 2024-01-02", r"lstm\_g\_0.3f0.1 2024-01-02"),
    ("n = 28–30, −1…1, ±2, ≥ 3, Δ, τ = 0.4 s", r"n = 28--30, $-$1\ldots{}1, $\pm$2, $\geq$ 3, $\Delta$, $\tau$ = 0.4 s"),
])
def test_tex_escape(text, tex):
    assert tex_escape(text) == tex


def test_every_mapped_character_is_ascii_latex():
    for ch in [*_MATH, *_TEXT]:
        assert tex_escape(f"a{ch}b").isascii(), ch


def test_markdown_escapes_bars_and_newlines_and_latex_stacks_line_breaks():
    df = pd.DataFrame({"μ|θ| (°)": ["1 / 2<br>3 / 4", "a\nb"]}, index=pd.Index(["x|y", "z"], name="assistant"))
    md = markdown(df)
    assert markdown_table_problems(md) == []
    assert md.splitlines()[0] == r"| assistant | μ\|θ\| (°) |" and md.splitlines()[3] == "| z | a<br>b |"
    tex = latex(df, "caption", align="c")
    assert r"\begin{tabular}[c]{@{}c@{}}1 / 2 \\ 3 / 4\end{tabular}" in tex and r"x$|$y" in tex


def test_a_malformed_markdown_table_is_caught():
    assert markdown_table_problems("| a | b |\n|---|---|\n| 1 | 2 | 3 |")
    assert markdown_table_problems("| a | b |\n| 1 | 2 |")
    assert markdown_table_problems("| a | b |\n|---|---|\n| μ|θ| | 2 |")


def test_a_table_of_every_symbol_compiles(tmp_path):
    symbols = "".join([*_MATH, *_TEXT]).replace("\n", "")
    df = pd.DataFrame({symbols: [symbols, "-1.5<br>2"], **{f"c{i}": [1.0, -2.25] for i in range(9)}},
                      index=pd.Index(["a_b", "c†"], name="name & #"))
    path = tmp_path / "table.tex"
    path.write_text(latex(df, f"caption {symbols}"))
    compile_tex([path], tmp_path)
