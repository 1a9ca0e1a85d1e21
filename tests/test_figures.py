"""Figure style: one resolution, distinct colour-blind-safe series, a unit on every axis."""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from PIL import Image  # noqa: E402

from vip import figures  # noqa: E402


def test_series_styles_stay_distinct_past_the_eight_colours():
    styles = figures.series_styles(32)
    assert len({tuple(s.values()) for s in styles}) == 32
    assert [s["color"] for s in styles[:8]] == figures.OKABE_ITO
    assert {s["linestyle"] for s in styles[:8]} == {"-"} and styles[8]["linestyle"] == "--"


def test_save_writes_the_resolution_and_the_axis_labels(tmp_path):
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    ax.set_xlabel("time (s)")
    ax.set_ylabel("joystick deflection d (−1…1)")
    path = figures.save(fig, tmp_path / "ok.png")
    assert plt.get_fignums() == []
    with Image.open(path) as img:
        assert round(img.info["dpi"][0]) == figures.DPI
    assert figures.problems(path) == []


def test_problems_names_a_low_resolution_a_missing_label_and_a_missing_unit(tmp_path):
    fig, (a, b) = plt.subplots(1, 2)
    a.plot([0, 1], [0, 1])
    a.set_ylabel("d")
    b.plot([0, 1], [0, 1])
    b.set_xlabel("assistant")  # categorical: no unit needed
    problems = figures.problems(figures.save(fig, tmp_path / "bad.png", dpi=100))
    assert any("100 dpi" in p for p in problems)
    assert any("axes 0: the x axis has ticks but no label" in p for p in problems)
    assert any("axes 0: y label 'd' gives no unit" in p for p in problems)
    assert any("axes 1: the y axis has ticks but no label" in p for p in problems)
    assert not any("axes 1: x" in p for p in problems)
    fig, ax = plt.subplots()
    fig.savefig(tmp_path / "plain.png")
    plt.close(fig)
    assert any("no axis labels recorded" in p for p in figures.problems(tmp_path / "plain.png"))
