"""Pick the digital-twin pilots from the DL zoo, train the VIP twins, report their fidelity.

    python -m vip.select_pilots                         # everything below, quick budgets
    python -m vip.select_pilots --profile paper         # VIP twins / assistant at paper budgets
    python -m vip.select_pilots --stages select         # only steps 1-3
    python -m vip.select_pilots -o data.vip.path=/real/vip_data_all.csv   # vip.train overrides

Steps (paper §4.2.1; REF chose the exemplars by hand, here the rule is code):

1. Every MARS zoo model (`vip-dl-*-mars`, newest version that is not an assistant instance)
   flies solo: 3 × 30-s trials in the `pyvip` physics (conf/physics/pyvip.yaml), the same
   seeded trials for every model. Features: the paper's Table 1 columns plus σ(ω) and μ|d|
   (crashes summed over the trials, the rest averaged).
2. k-means (k = 3, random_state 0) on the z-scored features. Clusters are labelled by the
   paper's rule: the cluster whose centroid oscillates most (σθ, μ|ω|, RMS ω) with the largest
   mean |d| is Bad, the one with the smallest values (small, intermittent actions) Good, the
   other Medium.
3. In each cluster, among the models trained on the matching subset (Good cluster → Good data,
   …), the exemplar is the one that best matches the group's synthetic people flown in the same
   physics — the framework's stand-in for "the VIP performance characterisation of that
   proficiency group": the smallest fidelity error (the largest relative difference over
   crashes, % destabilizing, mean |θ| and RMS ω, the acceptance criterion of a twin). The best
   `--confirm-top` candidates are re-flown on `--confirm-trials` trials and re-ranked (three
   trials of a Good pilot hold ~5 crashes: ±45 % Poisson noise). If the cluster holds no model
   of the matching subset, or none within ±35 % while one elsewhere is, the search widens to
   every model of that subset and the report says so. The exemplar's version gets the alias
   `<group>_mars`; the role model `vip-twin-<group>-mars` gets a version pointing at the same
   network, with the same alias (conf/pilot/<group>_mars.yaml). Zoo models fly as twins do:
   sampling their predictive distribution (vip.policies.dl, `stochastic`).
4. VIP twins: each selected architecture (arch, window, horizon) is retrained on the VIP data of
   3 people of its group (`model.source=vip model.people_per_group=3`) → aliases `<group>_vip`
   on `vip-twin-<group>-vip`. Three people are ~18 min of data, so the training continues from
   the group's MARS twin (`model.init_from`) at that twin's rate (`model.sample_rate_hz`, the
   200-Hz VIP rows decimated to 50 Hz) with a smaller learning rate (`--vip-lr`). A warm start
   does not always carry over (a 0.3 s → 0.1 s recurrent twin can come out hovering), so when the
   VIP twin is not within ±35 % of its people at any spread, the next confirmed MARS candidates
   of its group are warm-started in turn (`--vip-candidates`, default 3) and the nearest wins.
5. The Good architecture is retrained on MARS Good data with seed + 1 as a newer version of its
   name (tag instance=assistant): the assistant config of that architecture then loads a network
   distinct from the pilot (alias `good_mars` stays on the zoo version).
6. Twin fidelity: each twin's solo metrics (`--confirm-trials` trials) beside those of its group's
   synthetic people (`vip.data.synthetic`, the same people as in the generated files, the same
   trials each) in the same physics, the relative differences, the ±35 % check and the
   Good < Medium < Bad ordering.

The solo flights run in `--jobs` worker processes (default one per core, `vip.solo_flights`);
every flight is seeded by trial index, so the report does not depend on how many.

Reports: outputs/reports/pilot_selection.md (+ pilot_features.csv), logged to an MLflow run.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from vip.solo_flights import FEATURES, SoloFlights

ROOT = Path(__file__).resolve().parent.parent
CONF_DIR = ROOT / "conf"
GROUPS = ("good", "med", "bad")
SUBSET_OF_GROUP = {"good": "good", "med": "med", "bad": "bad"}
SYNTH_GROUP = {"good": "good", "med": "medium", "bad": "bad"}
OSCILLATION = ("sd_theta_deg", "mean_abs_omega_deg_s", "rms_omega_deg_s")
FIDELITY = ("crashes", "pct_destab", "mean_abs_theta_deg", "rms_omega_deg_s")
PAPER_EXEMPLARS = {"good": ("lstm", "good", 0.2, 0.0), "med": ("gru", "med", 0.3, 0.1), "bad": ("mlp", "bad", 0.5, 0.0)}
TOLERANCE = 0.35


def _paper_label(arch: str, subset: str, window_s: float, future_s: float) -> str:
    from vip.training.dl import fmt_seconds

    sub = {"good": "G", "med": "M", "bad": "B", "good_med": "GM", "good_med_bad": "GMB"}[subset]
    w = fmt_seconds(window_s) + (f"f{fmt_seconds(future_s)}" if future_s > 0 else "")
    return f"{arch.upper()}-{sub}-{w}"


# ---------------------------------------------------------------------------------------------
# Flying


def synthetic_people(source: str, group: str, population_seed: int, per_group: int | None = None):
    """The generated files' people of one group (MARS: all of the group; VIP: the first
    `per_group`, the ones the VIP twins are trained on)."""
    from vip.data import generate, synthetic

    people = generate.mars_people() if source == "mars" else generate.vip_people()
    chosen = [p for p in people if p.group == SYNTH_GROUP[group]]
    if per_group is not None:
        chosen = chosen[:per_group]
    return [synthetic.draw_person(p.group, p.index, population_seed) for p in chosen], [p.ppt_id for p in chosen]


# ---------------------------------------------------------------------------------------------
# Registry


def zoo_versions(source: str = "mars") -> list:
    """Newest non-assistant version of every `vip-dl-*-<source>` zoo model (no variant)."""
    from mlflow.tracking import MlflowClient

    from vip.training.dl import parse_registered_name

    client = MlflowClient()
    out = []
    for rm in client.search_registered_models(filter_string="name LIKE 'vip-dl-%'", max_results=1000):
        p = parse_registered_name(rm.name)
        if p is None or p["source"] != source or p["variant"]:
            continue
        versions = client.search_model_versions(f"name = '{rm.name}'", order_by=["version_number DESC"])
        versions = [v for v in versions if v.tags.get("instance") != "assistant"]
        if versions:
            out.append((p, versions[0]))
    return sorted(out, key=lambda pv: pv[1].name)


def point_role(role: str, alias: str, mv, spread: float = 1.0) -> object:
    """A version of the role model (e.g. vip-twin-good-mars) pointing at mv's network, with the
    twin's sampling spread as a tag (read by vip.policies.dl.dl_policy); alias on both."""
    from mlflow.exceptions import MlflowException
    from mlflow.tracking import MlflowClient

    client = MlflowClient()
    try:
        client.create_registered_model(role, description="digital-twin role; versions point at zoo networks")
    except MlflowException:
        pass
    kwargs = {"model_id": mv.model_id} if getattr(mv, "model_id", None) else {}
    rv = client.create_model_version(role, source=mv.source, run_id=mv.run_id,
                                     tags={"network": f"{mv.name}/{mv.version}", "spread": f"{spread:g}"}, **kwargs)
    client.set_registered_model_alias(role, alias, rv.version)
    client.set_registered_model_alias(mv.name, alias, mv.version)
    return rv


# ---------------------------------------------------------------------------------------------
# Selection


def zscore(x: np.ndarray, ref: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ref = x if ref is None else ref
    mu, sd = ref.mean(0), ref.std(0)
    sd = np.where(sd > 1e-12, sd, 1.0)
    return (x - mu) / sd, mu, sd


def label_clusters(z: pd.DataFrame, labels: np.ndarray) -> dict[int, str]:
    """Cluster id → good / med / bad by centroid oscillation + mean |d| (paper's rule)."""
    score = {}
    for c in np.unique(labels):
        cen = z[labels == c].mean()
        score[int(c)] = float(cen[list(OSCILLATION)].mean() + cen["mean_abs_d"])
    order = sorted(score, key=score.get)
    names = {order[0]: "good", order[-1]: "bad"}
    for c in order[1:-1]:
        names[c] = "med"
    return names


def fidelity_error(feats, ref) -> float:
    """The largest relative difference |twin − people| / people over the FIDELITY metrics: the
    acceptance criterion of a twin (≤ TOLERANCE passes), and so the exemplar score."""
    errs = []
    for k in FIDELITY:
        r = float(ref[k])
        errs.append(abs(float(feats[k]) - r) / abs(r) if abs(r) > 1e-9 else (0.0 if abs(float(feats[k])) < 1e-9 else np.inf))
    return float(max(errs))


def select(table: pd.DataFrame, references: dict[str, pd.Series]) -> tuple[pd.DataFrame, dict]:
    """k-means + labels + exemplar candidates. `table`: one row per model with FEATURES, arch, subset, …

    Per group, the candidates are the models of the matching subset in the cluster of that label,
    ranked by `fidelity_error` against the group's synthetic people (by z-space distance to the
    cluster centroid when there are no references). If no member of that pool is within
    TOLERANCE while a matching-subset model elsewhere is, the pool becomes every matching-subset
    model and the choice is marked `outside_cluster` (k-means over a zoo of under-trained models
    can put every good twin in one cluster). `choice[g]["ranked"]` lists the pool best first."""
    from sklearn.cluster import KMeans

    X = table[list(FEATURES)].to_numpy(float)
    Z, mu, sd = zscore(X)
    km = KMeans(n_clusters=3, random_state=0, n_init="auto").fit(Z)
    zt = pd.DataFrame(Z, columns=FEATURES, index=table.index)
    names = label_clusters(zt, km.labels_)
    table = table.copy()
    table["cluster"] = [names[int(c)] for c in km.labels_]
    choice = {}
    for g in GROUPS:
        ref = references.get(g)
        if ref is not None:
            score = np.array([fidelity_error(r, ref) for _, r in table.iterrows()])
        else:
            target = zt[table["cluster"] == g].mean().to_numpy()
            score = np.sqrt(((Z - target) ** 2).sum(1))
        table[f"score_{g}"] = score
        matching = (table["subset"] == SUBSET_OF_GROUP[g]).to_numpy()
        if not matching.any():
            raise RuntimeError(f"no zoo model trained on the {g} subset: train the zoo first "
                               "(python -m vip.train -m experiment=dl_zoo)")
        pool = matching & (table["cluster"] == g).to_numpy()
        fallback = not pool.any()
        outside = False
        if ref is not None and not fallback and not (score[pool] <= TOLERANCE).any() \
                and (score[matching] <= TOLERANCE).any():
            outside = True
        if fallback or outside:
            pool = matching
        ranked = [table.index[i] for i in np.flatnonzero(pool)[np.argsort(score[pool], kind="stable")]]
        everywhere = [table.index[i] for i in np.flatnonzero(matching)[np.argsort(score[matching], kind="stable")]]
        choice[g] = {"index": ranked[0], "ranked": ranked, "matching": everywhere, "fallback": fallback,
                     "outside_cluster": outside, "in_cluster": set(table.index[(table["cluster"] == g).to_numpy()]),
                     "reference": "synthetic people" if ref is not None else "cluster centroid"}
    return table, choice


def confirm(table: pd.DataFrame, choice: dict, references: dict, fly_candidates, top: int,
            spreads: tuple[float, ...] = (1.0,)) -> None:
    """Re-fly the `top` best candidates of each group with more trials (3 trials put a Good
    group's ~5 crashes at ±45 % Poisson noise), each at every sampling `spread`, and re-rank the
    (candidate, spread) pairs on those flights. If none is within TOLERANCE, the `top` best
    models of the matching subset outside the pool are flown too and the choice is marked
    `outside_cluster` when one of them wins. Updates `choice[g]` in place (index, spread,
    confirmed flights). `fly_candidates([(row, spread), …])` → their solo features, in order."""
    for g, ch in choice.items():
        ref = references.get(g)
        if ref is None:
            continue
        order = ch["ranked"] + [i for i in ch.get("matching", []) if i not in ch["ranked"]]
        flights = {}

        def fly_all(indices):
            keys = [(i, sp) for i in indices for sp in spreads]
            flights.update(zip(keys, fly_candidates([(table.loc[i], sp) for i, sp in keys])))

        fly_all(ch["ranked"][:max(top, 1)])
        errs = {key: fidelity_error(f, ref) for key, f in flights.items()}
        if min(errs.values()) > TOLERANCE:
            fly_all([i for i in ch.get("matching", []) if i not in ch["ranked"]][:max(top, 1)])
            errs = {key: fidelity_error(f, ref) for key, f in flights.items()}
        best = min(errs, key=lambda k: (errs[k], order.index(k[0]), -k[1]))
        ch["index"], ch["spread"] = best
        ch["confirmed"] = {key: {"error": errs[key], **flights[key]} for key in flights}
        if "in_cluster" in ch:
            ch["outside_cluster"] = best[0] not in ch["in_cluster"]


def vip_twin_sources(choice_g: dict) -> list[int]:
    """Zoo rows a VIP twin may continue from, best first: the group's MARS twin, then the other
    confirmed candidates by their best confirmed fidelity error."""
    best: dict[int, float] = {}
    for (i, _sp), c in choice_g.get("confirmed", {}).items():
        best[i] = min(best.get(i, np.inf), float(c["error"]))
    rest = sorted((i for i in best if i != choice_g["index"]), key=lambda i: (best[i], i))
    return [choice_g["index"], *rest]


def pick_vip_twin(sources: list, fit_and_fly, tries: int) -> tuple[dict, list[dict]]:
    """Warm-start VIP twins from `sources` in order until one is within TOLERANCE (at most
    `tries`); the one with the smallest fidelity error wins. `fit_and_fly(source)` → a dict with
    `error` (its best spread's fidelity error). Returns (winner, every twin tried)."""
    tried = []
    for src in sources[:max(tries, 1)]:
        tried.append(fit_and_fly(src))
        if tried[-1]["error"] <= TOLERANCE:
            break
    return min(tried, key=lambda t: t["error"]), tried


def best_spread(fly_spreads, ref, spreads: tuple[float, ...]) -> tuple[float, dict, dict]:
    """The sampling spread whose flight is nearest the people: (spread, its features, all flights).
    `fly_spreads(spreads)` → the features of a flight at each spread, in order."""
    flights = dict(zip(spreads, fly_spreads(spreads)))
    sp = min(flights, key=lambda k: (fidelity_error(flights[k], ref), -k))
    return sp, flights[sp], flights


# ---------------------------------------------------------------------------------------------
# Training through vip.train (in process: one training at a time, no second interpreter)


def train(overrides: list[str]) -> dict:
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from vip import train as vip_train

    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(config_name="train", overrides=overrides)
    vip_train.validate_train(cfg)
    out = vip_train.train(cfg)
    if not out or "failed" in out:
        raise RuntimeError(f"training failed: {' '.join(overrides)}")
    if "skipped" in out:  # already trained with this config and data: reuse that run's model
        from mlflow.tracking import MlflowClient

        client = MlflowClient()
        run = client.get_run(out["skipped"])
        name = run.data.tags["vip.registered_name"]
        mv = client.search_model_versions(f"name = '{name}' and run_id = '{run.info.run_id}'")[0]
        out = {"registered_name": name, "version": str(mv.version), **run.data.metrics}
    return out


def vip_twin_overrides(chosen: dict, people_per_group: int, lr: float) -> list[str]:
    """A VIP twin continues from its group's MARS twin, at that twin's rate, on the VIP data of
    `people_per_group` people: 3 people are too few to learn a twin from scratch (at 200 Hz a
    fresh MLP overfits in its first epoch and crashes ~20× more than the people it copies)."""
    from vip import registry

    mv = registry.resolve(f"models:/{chosen['network']}")
    rate = float(mv.tags.get("sample_rate_hz", 50.0))
    return [f"model.people_per_group={people_per_group}", f"model.sample_rate_hz={rate:g}",
            f"model.init_from=models:/{chosen['network']}", f"model.lr={lr:g}"]


def model_overrides(p: dict, source: str, subset: str) -> list[str]:
    from vip.training.dl import fmt_seconds

    return [f"model=dl/{p['arch']}", f"model.subset={subset}", f"model.window_s={fmt_seconds(p['window_s'])}",
            f"model.future_s={fmt_seconds(p['future_s'])}", f"model.source={source}"]


# ---------------------------------------------------------------------------------------------
# Report


def _fmt_row(d: dict) -> str:
    return " | ".join(f"{d[k]:.0f}" if k == "crashes" else f"{d[k]:.3f}" if k == "mean_abs_d" else f"{d[k]:.1f}"
                      for k in FEATURES)


def fidelity_rows(twin: dict, people: pd.DataFrame) -> tuple[dict, dict, bool]:
    ref = people.mean()
    rel, ok = {}, True
    for k in FIDELITY:
        r = (twin[k] - ref[k]) / ref[k] if abs(ref[k]) > 1e-9 else (0.0 if abs(twin[k]) < 1e-9 else np.inf)
        rel[k] = float(r)
        ok &= bool(abs(r) <= TOLERANCE)
    return ref.to_dict(), rel, ok


def write_report(path: Path, ctx: dict) -> None:
    L = []
    head = " | ".join(FEATURES)
    L += ["# Digital-twin pilot selection", "",
          f"Physics `{ctx['physics']}`, {ctx['n_trials']} × {ctx['duration_s']:g}-s solo trials per model "
          f"(seed {ctx['seed']}); crashes summed over the trials, the rest averaged. "
          f"Solo flights took {ctx['time_fly_s']:.0f} s for {len(ctx['table'])} models.", "",
          "## Zoo models and clusters (k-means, k = 3, z-scored features)", "",
          f"| model | paper label | cluster | {head} | test MAE |",
          "|" + "---|" * (len(FEATURES) + 4)]
    t = ctx["table"]
    for _, r in t.sort_values(["cluster", "name"]).iterrows():
        L.append(f"| {r['name']} | {r['label']} | {r['cluster']} | {_fmt_row(r)} | {r['test_mae']} |")
    L += ["", "Cluster labels follow the paper: highest oscillation (σθ, μ|ω|, RMS ω) + mean |d| → Bad, "
          "lowest → Good, the other → Medium.", "", "## Exemplars", "",
          "| group | chosen | paper | same as paper | cluster members of matching subset | chosen by |",
          "|---|---|---|---|---|---|"]
    for g in GROUPS:
        ch = ctx["choice"][g]
        r = t.loc[ch["index"]]
        paper = _paper_label(*PAPER_EXEMPLARS[g])
        n_match = int(((t["cluster"] == g) & (t["subset"] == SUBSET_OF_GROUP[g])).sum())
        how = ("smallest fidelity error vs the synthetic people" if ch["reference"] == "synthetic people"
               else "nearest to the cluster centroid")
        if ch.get("confirmed"):
            how += f", confirmed on {ctx.get('confirm_trials', '?')} trials among {len(ch['confirmed'])} candidates"
        if ch["fallback"]:
            how += " (FALLBACK: no matching model in the cluster)"
        if ch.get("outside_cluster"):
            how += f" (OUTSIDE its cluster: no matching model of the {g} cluster within ±{TOLERANCE:.0%})"
        L.append(f"| {g} | {r['label']} (`{r['name']}` v{r['version']}, spread {ch.get('spread', 1.0):g}) | {paper} | "
                 f"{'yes' if r['label'] == paper else 'no'} | {n_match} | {how} |")
    confirmed = [(g, key, c) for g in GROUPS for key, c in ctx["choice"][g].get("confirmed", {}).items()]
    if confirmed:
        L += ["", f"Candidates re-flown on {ctx.get('confirm_trials', '?')} trials at each sampling spread (fidelity "
              f"error = the largest |twin − people| / people over {', '.join(FIDELITY)}):", "",
              f"| group | candidate | spread | fidelity error | {head} |", "|" + "---|" * (len(FEATURES) + 4)]
        for g, (i, sp), c in confirmed:
            mark = " **chosen**" if (i, sp) == (ctx["choice"][g]["index"], ctx["choice"][g].get("spread")) else ""
            L.append(f"| {g} | {t.loc[i, 'label']}{mark} | {sp:g} | {100 * c['error']:.0f} % | {_fmt_row(c)} |")
    same = [g for g in GROUPS if t.loc[ctx['choice'][g]['index'], 'label'] == _paper_label(*PAPER_EXEMPLARS[g])]
    L += ["", f"Architectures matching the paper's exemplars: {len(same)} of 3"
          + (f" ({', '.join(same)})." if same else "."), ""]
    if ctx.get("references"):
        L += ["## Synthetic people of each group (same physics and trials)", "",
              f"| group | people | {head} |", "|" + "---|" * (len(FEATURES) + 2)]
        for g, ref in ctx["references"].items():
            L.append(f"| {g} | {ctx['ref_ids'][g]} | {_fmt_row(ref)} |")
        L.append("")
    if ctx.get("trained"):
        L += ["## Models trained by this selection", "",
              "| role | registered | continued from | test MAE | fit time (s) |", "|---|---|---|---|---|"]
        for role, out in ctx["trained"].items():
            src = f"`{out['from']}`" if out.get("from") else "—"
            L.append(f"| {role} | `{out['registered_name']}` v{out['version']} | {src} | {out['test_mae']:.4f} | "
                     f"{out['time_fit_s']:.0f} |")
        L.append("")
        flown = [(role, out) for role, out in ctx["trained"].items() if out.get("spread_flights")]
        if flown:
            L += [f"VIP twins flown on {ctx.get('confirm_trials', '?')} trials at each sampling spread "
                  "against their group's people:", "",
                  f"| twin | spread | fidelity error | {head} |", "|" + "---|" * (len(FEATURES) + 3)]
            for role, out in flown:
                for sp, c in out["spread_flights"].items():
                    mark = " **chosen**" if sp == out["spread"] else ""
                    L.append(f"| {role}{mark} | {sp:g} | {100 * c['error']:.0f} % | {_fmt_row(c)} |")
            L.append("")
    if ctx.get("fidelity"):
        L += ["## Twin fidelity: twin vs. the synthetic people of its group", "",
              f"Relative difference (twin − people) / people for {', '.join(FIDELITY)}; pass = all within "
              f"±{TOLERANCE:.0%}.", "",
              "| twin | who | " + head + " |", "|" + "---|" * (len(FEATURES) + 2)]
        for twin, f in ctx["fidelity"].items():
            L.append(f"| {twin} | twin | {_fmt_row(f['twin'])} |")
            L.append(f"| {twin} | people ({f['n_people']}: {f['ids']}) | {_fmt_row(f['people'])} |")
        L += ["", "| twin | " + " | ".join(f"Δ {k}" for k in FIDELITY) + " | within ±35 % |",
              "|" + "---|" * (len(FIDELITY) + 2)]
        for twin, f in ctx["fidelity"].items():
            L.append(f"| {twin} | " + " | ".join(f"{100 * f['rel'][k]:+.0f} %" for k in FIDELITY)
                     + f" | {'yes' if f['ok'] else 'no'} |")
        for src in ("mars", "vip"):
            tw = [f"{g}_{src}" for g in GROUPS if f"{g}_{src}" in ctx["fidelity"]]
            if len(tw) == 3:
                L += ["", f"Ordering Good < Medium < Bad across the {src.upper()} twins:"]
                for k in FIDELITY:
                    v = [ctx["fidelity"][x]["twin"][k] for x in tw]
                    L.append(f"- {k}: {' < '.join(f'{x:.1f}' for x in v)} → "
                             f"{'yes' if v[0] < v[1] < v[2] else 'no'}")
        L.append("")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(L))


# ---------------------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m vip.select_pilots", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="Steps, and what each writes: the module's docstring (vip/select_pilots.py).\n\n"
                                        "Examples:\n  python -m vip.select_pilots --profile quick\n"
                                        "  python -m vip.select_pilots --stages select --jobs 2")
    ap.add_argument("--stages", default="select,twins,assistant,fidelity",
                    help="comma list of select, twins, assistant, fidelity (default: all)")
    ap.add_argument("--profile", default="quick", choices=("quick", "paper"), help="budgets for the retrained models")
    ap.add_argument("--physics", default="pyvip", help="conf/physics/<name>.yaml (default pyvip)")
    ap.add_argument("--n-trials", type=int, default=3, help="solo trials per zoo model for the clustering (paper: 3)")
    ap.add_argument("--confirm-trials", type=int, default=10,
                    help="solo trials re-flown by the best candidates of each group, and by the twins for the "
                         "fidelity report (default 10)")
    ap.add_argument("--confirm-top", type=int, default=3, help="candidates per group re-flown")
    ap.add_argument("--spreads", default="1,0.875,0.75,0.625,0.5",
                    help="sampling spreads tried for each re-flown candidate and VIP twin "
                         "(default 1,0.875,0.75,0.625,0.5)")
    ap.add_argument("--duration-s", type=float, default=30.0)
    ap.add_argument("--seed", type=int, default=0, help="trial seed of the solo flights and training seed")
    ap.add_argument("--population-seed", type=int, default=0, help="seed of the generated synthetic population")
    ap.add_argument("--people-per-group", type=int, default=3, help="VIP people per group for the VIP twins")
    ap.add_argument("--vip-candidates", type=int, default=3,
                    help="MARS candidates of a group a VIP twin may be warm-started from, tried in turn until "
                         "one is within ±35 %% of its people (default 3)")
    ap.add_argument("--vip-lr", type=float, default=3e-4,
                    help="learning rate of the VIP twins, which continue from the MARS twins (default 3e-4)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                    help="worker processes for the solo flights (default: one per core; the numbers do not "
                         "depend on it)")
    ap.add_argument("--report", default="outputs/reports/pilot_selection.md")
    ap.add_argument("-o", "--override", action="append", default=[],
                    help="Hydra override for vip.train and the store (tracking.uri=..., data.vip.path=...)")
    args = ap.parse_args(argv)
    stages = set(args.stages.split(","))
    try:
        spreads = tuple(float(x) for x in args.spreads.split(","))
    except ValueError:
        ap.error(f"--spreads={args.spreads!r}: expected comma-separated numbers, e.g. 1,0.75,0.5")
    if not spreads or min(spreads) < 0:
        ap.error(f"--spreads={args.spreads!r}: expected numbers ≥ 0")
    bad = stages - {"select", "twins", "assistant", "fidelity"}
    if bad:
        ap.error(f"--stages: unknown {', '.join(sorted(bad))}")

    import mlflow
    import torch
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from vip import registry, tracking
    from vip.config import physics_params, to_container
    from vip.training.dl import parse_registered_name

    torch.set_num_threads(1)
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        base = compose(config_name="train", overrides=["model=dl/lstm", f"physics={args.physics}", *args.override])
    c = to_container(base)
    physics = physics_params(c["physics"])
    exp_id = tracking.prepare_store(c["tracking"])
    flights = SoloFlights(physics, args.n_trials, args.duration_s, args.seed, args.jobs)
    confirm_flights = SoloFlights(physics, args.confirm_trials, args.duration_s, args.seed, args.jobs)
    ctx = {"physics": args.physics, "n_trials": args.n_trials, "duration_s": args.duration_s, "seed": args.seed,
           "confirm_trials": args.confirm_trials, "trained": {}, "fidelity": {}, "references": {}, "ref_ids": {},
           "confirm_references": {}}
    report = Path(args.report)

    # references: the synthetic people of each group, same physics and trials
    people_ids = {}
    mars_people = {g: synthetic_people("mars", g, args.population_seed) for g in GROUPS}
    short = flights.people([mars_people[g][0] for g in GROUPS])
    long = confirm_flights.people([mars_people[g][0] for g in GROUPS])
    for g, s_flight, per_person in zip(GROUPS, short, long):
        ids = mars_people[g][1]
        ctx["references"][g] = s_flight.mean()
        ctx["confirm_references"][g] = per_person.mean()
        ctx["ref_ids"][g] = f"{len(ids)} MARS people"
        people_ids[("mars", g)] = (per_person, ", ".join(ids))

    chosen, sources = {}, {}
    if "select" in stages:
        t0 = time.perf_counter()
        rows = []
        versions = zoo_versions("mars")
        if not versions:
            raise SystemExit("vip.select_pilots: error: no MARS zoo model is registered in "
                             f"{mlflow.get_registry_uri()}; train them with: python -m vip.train -m experiment=dl_zoo")
        solo = flights.twins([(registry.load_torch(f"models:/{mv.name}/{mv.version}"), mv.name, 1.0)
                              for _, mv in versions])
        for (p, mv), feats in zip(versions, solo):
            rows.append({"name": mv.name, "version": mv.version, "arch": p["arch"], "subset": p["subset"],
                         "window_s": p["window_s"], "future_s": p["future_s"],
                         "label": _paper_label(p["arch"], p["subset"], p["window_s"], p["future_s"]),
                         "test_mae": mv.tags.get("test_mae", "?"), **feats})
            print(f"[vip] solo {mv.name} v{mv.version}: crashes {feats['crashes']:.0f}, "
                  f"mean|θ| {feats['mean_abs_theta_deg']:.1f}°, RMS ω {feats['rms_omega_deg_s']:.0f}°/s")
        ctx["time_fly_s"] = time.perf_counter() - t0
        table = pd.DataFrame(rows)
        table, choice = select(table, ctx["references"])

        def fly_candidates(pairs):
            uris = [f"models:/{r['name']}/{r['version']}" for r, _ in pairs]
            modules = {u: registry.load_torch(u) for u in dict.fromkeys(uris)}  # each network loaded once
            return confirm_flights.twins([(modules[u], r["name"], sp) for u, (r, sp) in zip(uris, pairs)])

        confirm(table, choice, ctx["confirm_references"], fly_candidates, args.confirm_top, spreads)
        ctx["table"], ctx["choice"] = table, choice
        for g in GROUPS:
            r = table.loc[choice[g]["index"]]
            mv = registry.resolve(f"models:/{r['name']}/{r['version']}")
            point_role(f"vip-twin-{g}-mars", f"{g}_mars", mv, choice[g].get("spread", 1.0))
            chosen[g] = {**parse_registered_name(r["name"]), "network": f"{r['name']}/{r['version']}"}
            sources[g] = [{**parse_registered_name(table.loc[i, "name"]),
                           "network": f"{table.loc[i, 'name']}/{table.loc[i, 'version']}"}
                          for i in vip_twin_sources(choice[g])]
            print(f"[vip] {g}_mars → {r['label']} ({r['name']} v{r['version']})")
        report.parent.mkdir(parents=True, exist_ok=True)
        table.to_csv(report.with_name("pilot_features.csv"), index=False)
    else:
        for g in GROUPS:
            mv = registry.resolve(f"models:/vip-twin-{g}-mars@{g}_mars", "python -m vip.select_pilots")
            chosen[g] = {**parse_registered_name(mv.tags["network"].split("/")[0]), "network": mv.tags["network"]}

    common = [f"profile={args.profile}", f"physics={args.physics}", *args.override]
    if "twins" in stages:
        for g in GROUPS:
            people, ids = synthetic_people("vip", g, args.population_seed, args.people_per_group)
            per_person = confirm_flights.people([people])[0]
            people_ids[("vip", g)] = (per_person, ", ".join(ids))  # the fidelity stage reuses this flight
            ref = per_person.mean()

            def fit_and_fly(src, g=g, ref=ref):
                out = train(model_overrides(src, "vip", SUBSET_OF_GROUP[g])
                            + vip_twin_overrides(src, args.people_per_group, args.vip_lr)
                            + [f"seed={args.seed}", *common])
                module = registry.load_torch(f"models:/{out['registered_name']}/{out['version']}")
                sp, _, by_spread = best_spread(
                    lambda xs: confirm_flights.twins([(module, f"{g}_vip", x) for x in xs]), ref, spreads)
                out["spread"], out["from"] = sp, src["network"]
                out["spread_flights"] = {x: {**f, "error": fidelity_error(f, ref)} for x, f in by_spread.items()}
                out["error"] = out["spread_flights"][sp]["error"]
                print(f"[vip] {g}_vip from {src['network']}: {out['registered_name']} v{out['version']}, "
                      f"spread {sp:g} (" + ", ".join(f"{x:g}: {100 * f['error']:.0f} %"
                                                     for x, f in out["spread_flights"].items()) + ")")
                return out

            best, tried = pick_vip_twin(sources.get(g) or [chosen[g]], fit_and_fly, args.vip_candidates)
            mv = registry.resolve(f"models:/{best['registered_name']}/{best['version']}")
            point_role(f"vip-twin-{g}-vip", f"{g}_vip", mv, best["spread"])
            print(f"[vip] {g}_vip → {mv.name} v{mv.version} (from {best['from']}), spread {best['spread']:g}")
            for k, out in enumerate(tried, 1):
                ctx["trained"][f"{g}_vip" if out is best else f"{g}_vip try {k} (not chosen)"] = out
    if "assistant" in stages:
        out = train(model_overrides(chosen["good"], "mars", "good") + [f"seed={args.seed + 1}", *common])
        from mlflow.tracking import MlflowClient

        MlflowClient().set_model_version_tag(out["registered_name"], out["version"], "instance", "assistant")
        ctx["trained"]["good assistant instance"] = out
    if "fidelity" in stages:
        twins = {}
        for src in ("mars", "vip"):
            for g in GROUPS:
                try:
                    twins[(src, g)] = registry.resolve(f"models:/vip-twin-{g}-{src}@{g}_{src}")
                except registry.ModelNotRegistered:
                    continue
        solo = confirm_flights.twins([(registry.load_torch(f"models:/vip-twin-{g}-{src}@{g}_{src}"), f"{g}_{src}",
                                       float(mv.tags.get("spread", 1.0))) for (src, g), mv in twins.items()])
        vip_people = {g: synthetic_people("vip", g, args.population_seed, args.people_per_group)
                      for src, g in twins if src == "vip" and ("vip", g) not in people_ids}
        people_ids.update({("vip", g): (per_person, ", ".join(vip_people[g][1])) for g, per_person in
                           zip(vip_people, confirm_flights.people([p for p, _ in vip_people.values()]))})
        for ((src, g), mv), feats in zip(twins.items(), solo):
            twin, (per_person, ids) = f"{g}_{src}", people_ids[(src, g)]
            ref, rel, ok = fidelity_rows(feats, per_person)
            ctx["fidelity"][twin] = {"twin": feats, "people": ref, "rel": rel, "ok": ok,
                                     "n_people": len(per_person), "ids": ids, "network": mv.tags.get("network")}
            print(f"[vip] fidelity {twin}: " + ", ".join(f"{k} {100 * rel[k]:+.0f} %" for k in FIDELITY))
    if "table" not in ctx:
        prev = report.with_name("pilot_features.csv")
        if prev.exists():
            ctx["table"] = pd.read_csv(prev)
            ctx["choice"] = {g: {"index": int(ctx["table"].index[ctx["table"]["name"] == registry.resolve(
                f"models:/vip-twin-{g}-mars@{g}_mars").tags["network"].split("/")[0]][0]), "fallback": False,
                "reference": "synthetic people"} for g in GROUPS}
            ctx["time_fly_s"] = float("nan")
    if "table" in ctx:
        write_report(report, ctx)
        with mlflow.start_run(experiment_id=exp_id, run_name="select_pilots",
                              tags={"vip.kind": "select_pilots", "vip.git_commit": tracking.git_commit()}):
            mlflow.log_params({"physics": args.physics, "n_trials": args.n_trials, "duration_s": args.duration_s,
                               "seed": args.seed, "profile": args.profile, "stages": args.stages})
            mlflow.log_artifact(str(report))
            if report.with_name("pilot_features.csv").exists():
                mlflow.log_artifact(str(report.with_name("pilot_features.csv")))
        print(f"[vip] report: {report}")
    return 0


if __name__ == "__main__":
    from vip.registry import ModelNotRegistered

    try:
        sys.exit(main())
    except ModelNotRegistered as e:  # a missing or pickled model: one line, as the other entry points
        print(f"vip.select_pilots: error: {e}", file=sys.stderr)
        sys.exit(2)
