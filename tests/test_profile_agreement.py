"""Sign agreement of two reports' Table 3 (vip.profile_agreement)."""
import pandas as pd
import pytest

from vip import profile_agreement as pa


def table(diffs, n):
    rows = [{"pilot": p, "assistant": a, "metric": m, "diff": d, "n": n} for (p, a, m), d in diffs.items()]
    return pd.DataFrame(rows)


def test_signs_are_compared_cell_by_cell_and_unmatched_cells_left_out(tmp_path):
    a = table({("good", "sac", "crashes"): -3.0, ("bad", "sac", "crashes"): 2.0, ("good", "sac", "pct_destab"): 0.0,
               ("good", "ddpg", "crashes"): -1.0}, 10)
    b = table({("good", "sac", "crashes"): -1.0, ("bad", "sac", "crashes"): -2.0, ("good", "sac", "pct_destab"): 0.0}, 30)
    (tmp_path / "a").mkdir(), (tmp_path / "b").mkdir()
    a.to_csv(tmp_path / "a" / "table3_long.csv", index=False)
    b.to_csv(tmp_path / "b" / "table3_long.csv", index=False)
    path = pa.write(tmp_path / "a", tmp_path / "b", tmp_path, labels=("quick", "paper"))
    s = pd.read_csv(tmp_path / "profile_agreement.csv").set_index("metric")
    assert (s.loc["crashes", "cells"], s.loc["crashes", "agree"]) == (2, 1)
    assert (s.loc["pct_destab", "cells"], s.loc["pct_destab", "agree"]) == (1, 1)  # two zeros agree
    assert (s.loc["all", "cells"], s.loc["all", "agree"]) == (3, 2)
    text = path.read_text()
    assert "1 cell(s) of quick have no match" in text and "| crashes | 2 | 1 | 50% |" in text
    assert "10 (quick) and 30 (paper)" in text


def test_a_missing_report_is_one_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="table3_long.csv not found"):
        pa.read_table3(tmp_path)
