"""The paper's Table 3 ships complete, and agreement and findings are recomputed from real frames."""
import re

import numpy as np
import pandas as pd
import pytest

from vip import paper_agreement as pa
from vip.differences import TABLE_METRICS, table3
from vip.report import assistant_families, write_paper_agreement, write_table3_by_n

# The paper's Table 1 (solo exemplars; crashes summed over 3 trials, the rest averaged).
SOLO = {
    "good_mars": [7, 15.9, 16.6, 21.5, 53.3, 70.6], "good_vip": [17, 54.0, 20.3, 23.7, 53.0, 77.7],
    "med_mars": [9, 21.4, 20.1, 18.9, 68.3, 93.9], "med_vip": [40, 63.3, 28.8, 29.7, 122.7, 152.3],
    "bad_mars": [27, 36.7, 21.4, 25.9, 114.1, 135.9], "bad_vip": [23, 52.8, 19.4, 14.3, 57.4, 92.2],
}
FAMILIES = {"sac": "rl", "sac_airl": "rl", "ddpg": "rl", "mlp_gmb_0": "dl", "lstm_g_0.2": "dl"}


def study(n: int = 30, effect=None, spread: float = 0.5) -> pd.DataFrame:
    """Per-trial frame of a grid whose assisted − solo effects per trial are the paper's Table 3
    (crashes per trial = the printed sum / 3) and whose solo means are the paper's Table 1. A solo
    trial deviates by ±spread and its assisted partner by ±2·spread (alternating, so the
    differences of the means are exact and each trial's difference deviates by ±spread)."""
    paper = pa.paper_table3() if effect is None else effect
    wobble = spread * np.where(np.arange(n) % 2, 1.0, -1.0)
    rows = []
    for pilot, solo in SOLO.items():
        base = {m: v / 3 if m == "crashes" else v for m, v in zip(TABLE_METRICS, solo)}
        for assistant in ["none"] + list(dict.fromkeys(paper["assistant"])):
            eff = paper[(paper["assistant"] == assistant) & (paper["pilot"] == pilot)].set_index("metric")["value"]
            for i in range(n):
                row = {"pilot": pilot, "assistant": assistant, "seed": 0, "baseline_key": f"b-{pilot}", "trial": i,
                       "run_id": f"{pilot}/{assistant}"}
                for m in TABLE_METRICS:
                    d = 0.0 if assistant == "none" else (eff[m] / 3 if m == "crashes" else eff[m])
                    row[m] = base[m] + d + (wobble[i] if assistant == "none" else 2 * wobble[i])
                rows.append(row)
    return pd.DataFrame(rows)


def markdown_tables(text: str) -> list[list[str]]:
    """The Markdown tables of a text, each checked to have as many cells in every row as in its
    header (a '|' inside a cell must be escaped)."""
    blocks, block = [], []
    for line in text.splitlines() + [""]:
        if line.startswith("|"):
            block.append(line)
        elif block:
            blocks.append(block)
            block = []
    for b in blocks:
        widths = {len(re.findall(r"(?<!\\)\|", ln)) for ln in b}
        assert len(widths) == 1, b
    return blocks


def evidence(trials, families=FAMILIES):
    return pa.Evidence(trials, table3(trials), families, alpha=0.05, alike_within=0.35)


def test_the_paper_table_is_complete_and_transcribed():
    p = pa.paper_table3()
    assert len(p) == 180 and not p.duplicated(["assistant", "metric", "pilot"]).any()
    assert sorted(p["assistant"].unique()) == sorted(pa.PAPER_ASSISTANTS)
    assert set(p["metric"]) == set(TABLE_METRICS) and set(p["pilot"]) == set(pa.PILOTS)
    v = p.set_index(["assistant", "metric", "pilot"])["value"]
    assert v[("sac", "mean_abs_theta_deg", "bad_vip")] == -1.0      # the cell printed without its slash
    assert v[("sac", "crashes", "good_mars")] == 0 and (p["value"] == 0).sum() == 1
    assert v[("sac_airl", "crashes", "med_vip")] == -33
    assert v[("lstm_g_0.2", "rms_omega_deg_s", "bad_vip")] == 24.8
    assert v[("mlp_gmb_0", "pct_destab", "good_mars")] == -0.5
    assert p.loc[p["assistant"] == "sac_airl"].query("metric == 'crashes'")["value"].sum() == -86


def test_agreement_recomputed_from_table3_long(tmp_path):
    trials = study()
    flip = trials["assistant"].eq("ddpg") & trials["pilot"].isin(["bad_mars", "good_vip"])
    trials.loc[flip, "crashes"] += 20.0                         # ddpg's crash cells there change sign
    trials = trials[trials["assistant"] != "lstm_g_0.2"]        # one assistant not run
    table3(trials).to_csv(tmp_path / "table3_long.csv", index=False)
    t3 = pd.read_csv(tmp_path / "table3_long.csv")
    cells = pa.sign_agreement(t3, alpha=0.05)
    shares = pa.agreement_shares(cells).set_index(["metric", "assistant"])

    paper = pa.paper_table3().query("assistant == 'ddpg' and metric == 'crashes'").set_index("pilot")["value"]
    ours = t3.query("assistant == 'ddpg' and metric == 'crashes'").set_index("pilot")["diff"]
    by_hand = int((np.sign(ours) == np.sign(paper.reindex(ours.index))).sum())
    assert by_hand == 4
    assert shares.loc[("crashes", "ddpg"), ["n_cells", "n_match"]].tolist() == [6, by_hand]
    assert shares.loc[("crashes", "ddpg"), "share"] == pytest.approx(4 / 6)
    assert shares.loc[("all", "lstm_g_0.2"), "n_cells"] == 0 and np.isnan(shares.loc[("all", "lstm_g_0.2"), "share"])
    assert shares.loc[("all", "all"), "n_cells"] == 144
    assert shares.loc[("all", "all"), "n_match"] == 142           # all but the two flipped cells
    assert cells["match"].isna().sum() == 36


def test_a_paper_zero_agrees_only_with_no_significant_change():
    t3 = pd.DataFrame({"assistant": ["sac"] * 2, "metric": ["crashes"] * 2, "pilot": ["good_mars", "med_mars"],
                       "diff": [4.0, 3.0], "t_p_holm": [0.2, 0.2], "n": [30, 30]})
    cells = pa.sign_agreement(t3, alpha=0.05).set_index(["assistant", "metric", "pilot"])
    assert cells.loc[("sac", "crashes", "good_mars"), "match"]          # paper 0, not significant
    assert not cells.loc[("sac", "crashes", "med_mars"), "match"]       # paper −5, store +3
    zero = ("sac", "crashes", "good_mars")
    t3.loc[0, "t_p_holm"] = 0.001
    assert not pa.sign_agreement(t3, alpha=0.05).set_index(["assistant", "metric", "pilot"]).loc[zero, "match"]
    t3.loc[0, "diff"] = 0.0
    assert pa.sign_agreement(t3, alpha=0.05).set_index(["assistant", "metric", "pilot"]).loc[zero, "match"]


def test_the_paper_findings_hold_on_the_paper_numbers():
    f = pa.findings(evidence(study()))
    assert f.loc["sac_airl_strongest", "verdict"] == pa.HOLDS
    assert f.loc["sac_airl_every_pilot", "verdict"] == pa.HOLDS
    assert f.loc["mlp_gmb_0_like_sac_airl_good_mars", "verdict"] == pa.HOLDS
    for key in ("sac_airl_crashes", "sac_airl_pct_destab", "sac_airl_rms_omega", "ddpg_crashes", "ddpg_pct_destab",
                "mlp_gmb_0_crashes", "rl_beats_dl", "ddpg_transfer", "shown_reduce_somewhere"):
        assert f.loc[key, "verdict"] == pa.HOLDS, key
    for key in ("med_vip_worse", "bad_vip_like_med_mars", "good_alike"):
        assert f.loc[key, "verdict"] == pa.HOLDS, key
    assert f.loc["ddpg_crashes", "n"] == 180 and f.loc["ddpg_crashes", "p"] < 1e-6
    assert f.loc["rl_beats_dl", "n"] == 180
    # MLP-GMB-0's % destab. among the MARS twins: −0.5, +7.0, −8.8 per trial ± 0.5: no significant mean
    assert f.loc["mlp_gmb_0_transfer", "verdict"] == pa.FAILS


def test_findings_turn_when_the_store_disagrees_or_lacks_cells():
    trials = study()
    worse = (trials["assistant"] == "sac_airl") & (trials["pilot"] == "bad_vip")
    trials.loc[worse, "crashes"] += 10.0
    f = pa.findings(evidence(trials))
    assert f.loc["sac_airl_every_pilot", "verdict"] == pa.FAILS
    assert "5 of 6 below 0" in f.loc["sac_airl_every_pilot", "statistic"]
    assert f.loc["sac_airl_strongest", "verdict"] == pa.FAILS

    f = pa.findings(evidence(trials[trials["assistant"] != "lstm_g_0.2"], {"sac": "rl", "ddpg": "rl"}))
    assert f.loc["shown_reduce_somewhere", "verdict"] == pa.NOT_RUN
    assert "lstm_g_0.2/good_mars" in f.loc["shown_reduce_somewhere", "statistic"]
    assert f.loc["rl_beats_dl", "verdict"] == pa.NOT_RUN                 # no DL assistant known
    assert f.loc["ddpg_crashes", "verdict"] == pa.HOLDS
    assert np.isnan(f.loc["rl_beats_dl", "p"])


def test_families_come_from_the_assistant_target():
    cells = pd.DataFrame({"assistant": ["sac", "lstm_g_0.2", "pd", "none"],
                          "assistant_target": ["vip.policies.rl.registered", "vip.policies.dl.dl_policy",
                                               "vip.policies.analytic.PDAssistant", ""]})
    fam = assistant_families(cells, {"rl": "vip.policies.rl", "dl": "vip.policies.dl"})
    assert fam == {"sac": "rl", "lstm_g_0.2": "dl"}


def test_agreement_report_is_valid_markdown(tmp_path):
    trials = study()
    t3 = table3(trials)
    write_paper_agreement(pa.sign_agreement(t3, 0.05), pa.findings(evidence(trials)), "n = 30 trials per cell",
                          3, 0.05, tmp_path)
    text = (tmp_path / "paper_agreement.md").read_text()
    assert "n = 30 trials per cell" in text and "(here: sac crashes good_mars)" in text
    blocks = markdown_tables(text)
    assert [len(b) for b in blocks] == [2 + len(TABLE_METRICS) + 1, 2 + len(pa.FINDINGS)]
    assert blocks[0][0] == "| metric | sac | sac_airl | ddpg | mlp_gmb_0 | lstm_g_0.2 | all |"
    assert pd.read_csv(tmp_path / "paper_findings.csv", index_col="finding").shape[0] == len(pa.FINDINGS)


def test_table3_at_the_paper_n_beside_the_full_n(tmp_path):
    trials = study(n=30, spread=3.0)
    small, full = table3(trials[trials["trial"] < 3]), table3(trials)
    written, summary = write_table3_by_n(small, full, 3, 30, 0.05, tmp_path)
    both = pd.read_csv(tmp_path / "table3_by_n.csv")
    assert sorted(both["n_trials"].unique()) == [3, 30] and set(both.groupby("n_trials")["n"].max()) == {3, 30}
    text = written["table3_by_n"].read_text()
    n3, n30 = summary["metrics"]["n_significant_holm_small_n"], summary["metrics"]["n_significant_holm_full_n"]
    assert (n3, n30) == ((small["t_p_holm"] < 0.05).sum(), (full["t_p_holm"] < 0.05).sum()) and n3 < n30
    assert f"{int(n3)} of 180 at n = 3 trials per cell, {int(n30)} at n = 30" in summary["line"]
    assert f"| all | 180 | {int(n3)} | {int(n30)} |" in text
    assert [len(b) for b in markdown_tables(text)] == [2 + len(TABLE_METRICS) + 1, 2 + 30]
    three = trials[trials["trial"] < 3]
    written, summary = write_table3_by_n(table3(three), table3(three), 3, 3, 0.05, tmp_path)
    assert "hold 3 trials each, no more than the paper's 3" in summary["line"] and summary["metrics"] == {}
    assert not (tmp_path / "table3_by_n.csv").exists()                 # no duplicate of Table 3
