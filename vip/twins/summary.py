"""The pilot selection's Markdown summary (outputs/reports/pilot_selection.md).

What it shows: the zoo's solo features and clusters, each group's exemplar and how it was chosen
(with every confirmation flight), the synthetic people it was measured against, the models the
selection trained (every VIP-twin try at every spread) and the twins' fidelity.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from vip.solo_flights import FEATURES
from vip.twins.choose import PAPER_EXEMPLARS, Choice, paper_label
from vip.twins.fidelity import FIDELITY, GROUPS, SUBSET_OF_GROUP, TwinFidelity
from vip.twins.fit import Trained


@dataclass
class Summary:
    """Everything the summary reports; the stages fill what they ran."""

    physics: str                     # the physics preset's name
    n_trials: int                    # solo trials per zoo model for the clustering
    duration_s: float                # of each solo trial
    seed: int
    confirm_trials: int              # solo trials of the confirmation and fidelity flights
    tolerance: float                 # a twin passes within ± this relative difference
    table: pd.DataFrame              # one row per zoo model (vip.twins.choose.zoo_row + cluster)
    choice: dict[str, Choice]
    time_fly_s: float = math.nan     # wall time of the zoo's solo flights
    references: dict[str, pd.Series] = field(default_factory=dict)  # group → its people's mean features
    ref_ids: dict[str, str] = field(default_factory=dict)           # group → who they are
    trained: dict[str, Trained] = field(default_factory=dict)       # role → model
    fidelity: dict[str, TwinFidelity] = field(default_factory=dict)  # twin (good_mars, …) → fidelity


def _fmt_row(d) -> str:
    return " | ".join(f"{d[k]:.0f}" if k == "crashes" else f"{d[k]:.3f}" if k == "mean_abs_d" else f"{d[k]:.1f}"
                      for k in FEATURES)


def write_report(path: Path, s: Summary) -> None:
    L = []
    head = " | ".join(FEATURES)
    t = s.table
    L += ["# Digital-twin pilot selection", "",
          f"Physics `{s.physics}`, {s.n_trials} × {s.duration_s:g}-s solo trials per model "
          f"(seed {s.seed}); crashes summed over the trials, the rest averaged. "
          f"Solo flights took {s.time_fly_s:.0f} s for {len(t)} models.", "",
          "## Zoo models and clusters (k-means, k = 3, z-scored features)", "",
          f"| model | paper label | cluster | {head} | test MAE |",
          "|" + "---|" * (len(FEATURES) + 4)]
    for _, r in t.sort_values(["cluster", "name"]).iterrows():
        L.append(f"| {r['name']} | {r['label']} | {r['cluster']} | {_fmt_row(r)} | {r['test_mae']} |")
    L += ["", "Cluster labels follow the paper: highest oscillation (σθ, μ|ω|, RMS ω) + mean |d| → Bad, "
          "lowest → Good, the other → Medium.", "", "## Exemplars", "",
          "| group | chosen | paper | same as paper | cluster members of matching subset | chosen by |",
          "|---|---|---|---|---|---|"]
    for g in GROUPS:
        ch = s.choice[g]
        r = t.loc[ch.index]
        paper = paper_label(*PAPER_EXEMPLARS[g])
        n_match = int(((t["cluster"] == g) & (t["subset"] == SUBSET_OF_GROUP[g])).sum())
        how = ("smallest fidelity error vs the synthetic people" if ch.reference == "synthetic people"
               else "nearest to the cluster centroid")
        if ch.confirmed:
            how += f", confirmed on {s.confirm_trials} trials among {len(ch.confirmed)} candidates"
        if ch.fallback:
            how += " (FALLBACK: no matching model in the cluster)"
        if ch.outside_cluster:
            how += f" (OUTSIDE its cluster: no matching model of the {g} cluster within ±{s.tolerance:.0%})"
        L.append(f"| {g} | {r['label']} (`{r['name']}` v{r['version']}, spread {ch.spread:g}) | {paper} | "
                 f"{'yes' if r['label'] == paper else 'no'} | {n_match} | {how} |")
    confirmed = [(g, key, c) for g in GROUPS for key, c in s.choice[g].confirmed.items()]
    if confirmed:
        L += ["", f"Candidates re-flown on {s.confirm_trials} trials at each sampling spread (fidelity "
              f"error = the largest |twin − people| / people over {', '.join(FIDELITY)}):", "",
              f"| group | candidate | spread | fidelity error | {head} |", "|" + "---|" * (len(FEATURES) + 4)]
        for g, (i, sp), c in confirmed:
            mark = " **chosen**" if (i, sp) == (s.choice[g].index, s.choice[g].spread) else ""
            L.append(f"| {g} | {t.loc[i, 'label']}{mark} | {sp:g} | {100 * c['error']:.0f} % | {_fmt_row(c)} |")
    same = [g for g in GROUPS if t.loc[s.choice[g].index, 'label'] == paper_label(*PAPER_EXEMPLARS[g])]
    L += ["", f"Architectures matching the paper's exemplars: {len(same)} of 3"
          + (f" ({', '.join(same)})." if same else "."), ""]
    if s.references:
        L += ["## Synthetic people of each group (same physics and trials)", "",
              f"| group | people | {head} |", "|" + "---|" * (len(FEATURES) + 2)]
        for g, ref in s.references.items():
            L.append(f"| {g} | {s.ref_ids[g]} | {_fmt_row(ref)} |")
        L.append("")
    if s.trained:
        L += ["## Models trained by this selection", "",
              "| role | registered | continued from | test MAE | fit time (s) |", "|---|---|---|---|---|"]
        for role, out in s.trained.items():
            src = f"`{out.continued_from}`" if out.continued_from else "—"
            L.append(f"| {role} | `{out.registered_name}` v{out.version} | {src} | {out.test_mae:.4f} | "
                     f"{out.time_fit_s:.0f} |")
        L.append("")
        flown = [(role, out) for role, out in s.trained.items() if out.spread_flights]
        if flown:
            L += [f"VIP twins flown on {s.confirm_trials} trials at each sampling spread "
                  "against their group's people:", "",
                  f"| twin | spread | fidelity error | {head} |", "|" + "---|" * (len(FEATURES) + 3)]
            for role, out in flown:
                for sp, c in out.spread_flights.items():
                    mark = " **chosen**" if sp == out.spread else ""
                    L.append(f"| {role}{mark} | {sp:g} | {100 * c['error']:.0f} % | {_fmt_row(c)} |")
            L.append("")
    if s.fidelity:
        L += ["## Twin fidelity: twin vs. the synthetic people of its group", "",
              f"Relative difference (twin − people) / people for {', '.join(FIDELITY)}; pass = all within "
              f"±{s.tolerance:.0%}.", "",
              "| twin | who | " + head + " |", "|" + "---|" * (len(FEATURES) + 2)]
        for twin, f in s.fidelity.items():
            L.append(f"| {twin} | twin | {_fmt_row(f.twin)} |")
            L.append(f"| {twin} | people ({f.n_people}: {f.ids}) | {_fmt_row(f.people)} |")
        L += ["", "| twin | " + " | ".join(f"Δ {k}" for k in FIDELITY) + f" | within ±{100 * s.tolerance:.0f} % |",
              "|" + "---|" * (len(FIDELITY) + 2)]
        for twin, f in s.fidelity.items():
            L.append(f"| {twin} | " + " | ".join(f"{100 * f.rel[k]:+.0f} %" for k in FIDELITY)
                     + f" | {'yes' if f.ok else 'no'} |")
        for src in ("mars", "vip"):
            tw = [f"{g}_{src}" for g in GROUPS if f"{g}_{src}" in s.fidelity]
            if len(tw) == 3:
                L += ["", f"Ordering Good < Medium < Bad across the {src.upper()} twins:"]
                for k in FIDELITY:
                    v = [s.fidelity[x].twin[k] for x in tw]
                    L.append(f"- {k}: {' < '.join(f'{x:.1f}' for x in v)} → "
                             f"{'yes' if v[0] < v[1] < v[2] else 'no'}")
        L.append("")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(L))
