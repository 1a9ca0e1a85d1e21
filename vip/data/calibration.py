"""Population report: does the synthetic population perform like the paper's pilots?

`python -m vip.data.calibration [--seed 0] [--out outputs/reports]` runs every MARS-population
person solo in the VIP (`pyvip` physics, 3 × 30 s each, through the engine), compares each
group's mean with the paper's Table 1 MARS column, and writes `population.md` plus a phase plot
per group and P(destabilizing) / P(corrective) against |θ| (the paper's Fig. 3). It also runs
the same people in the physics of the MARS-format file (`mars_device`, 3 × 100 s) to show the MARS-format data stays plausible.
If a tracking URI is configured (`--tracking-uri` or MLFLOW_TRACKING_URI) the table, the checks
and the figures are logged to MLflow as well.

Acceptance (checked and printed in the report): Good < Medium < Bad for crashes, % destab and
RMS ω; every group mean within ±35 % of the paper's value; P(destabilizing) falls as |θ| grows
for every group (negative least-squares slope over the |θ| bins and last bin below the first).
"""
from __future__ import annotations

import argparse
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from vip import figures, metrics, plots  # noqa: E402
from vip.data import generate, synthetic  # noqa: E402
from vip.sim.engine import TrialParams, simulate  # noqa: E402
from vip.tables import markdown

# Paper Table 1, MARS column (crashes summed over 3 × 30 s, the rest 3-trial means).
PAPER = pd.DataFrame(
    {"crashes": [7, 9, 27], "pct_destab": [15.9, 21.4, 36.7], "mean_abs_theta_deg": [16.6, 20.1, 21.4],
     "sd_theta_deg": [21.5, 18.9, 25.9], "mean_abs_omega_deg_s": [53.3, 68.3, 114.1],
     "rms_omega_deg_s": [70.6, 93.9, 135.9]},
    index=list(synthetic.GROUP_NAMES))
ORDERED = ("crashes", "pct_destab", "rms_omega_deg_s")
TOLERANCE = 0.35
THETA_BINS_DEG = np.arange(0.0, 65.0, 5.0)
IDLE_ABS_D = 0.02  # MARS-Analysis-Code Joystick_Control.m: |joystick| < 0.02 is "no deflection"


def solo_logs(physics_params, seed: int = 0, n_trials: int = 3, duration_s: float = 30.0,
              population_seed: int | None = None) -> dict[str, pd.DataFrame]:
    """Per group: the per-step log frame of every person's solo trials (column `person` added).

    All trials of a group run as one engine batch; person p owns trials p·n … p·n + n − 1."""
    population_seed = seed if population_seed is None else population_seed
    people = generate.mars_people()
    out = {}
    for g in synthetic.GROUP_NAMES:
        group = [p for p in people if p.group == g]
        params = [synthetic.draw_person(g, p.index, population_seed) for p in group]
        pilot = synthetic.population_pilot(params, n_trials, name=f"human_{g}")
        log = simulate(physics_params, TrialParams(n_trials=n_trials * len(group), duration_s=duration_s,
                                                   seed=seed), pilot)
        frame = log.to_frame()
        frame["person"] = frame["trial"] // n_trials
        out[g] = frame
    return out


def per_person(frame: pd.DataFrame) -> pd.DataFrame:
    """Table 1 convention per person: crashes summed over its trials, the rest averaged."""
    pt = metrics.per_trial(frame)
    pt["person"] = frame.groupby("trial")["person"].first().reindex(pt.index).to_numpy()
    rows = {person: metrics.aggregate(g.drop(columns="person")) for person, g in pt.groupby("person")}
    return pd.DataFrame.from_dict(rows, orient="index")


def group_table(logs: dict[str, pd.DataFrame]) -> pd.DataFrame:
    return pd.DataFrame({g: per_person(f)[list(PAPER.columns)].mean() for g, f in logs.items()}).T


def deflection_probabilities(frame: pd.DataFrame, bins_deg=THETA_BINS_DEG,
                             min_abs_d: float = IDLE_ABS_D) -> pd.DataFrame:
    """P(destabilizing) and P(corrective) among discrete commands, per |θ| bin (paper Fig. 3).

    A command is a deflection with |d| ≥ min_abs_d (MARS analysis code counts |joystick| < 0.02
    as idle); corrective: sign(d) = −sign(θ) (pushes back towards upright)."""
    theta, omega, d = (frame[c].to_numpy(float) for c in ("theta_deg", "omega_deg_s", "d"))
    moving = np.abs(d) >= min_abs_d
    destab = metrics.destabilizing(theta, omega, d)
    corrective = moving & (np.sign(d) == -np.sign(theta))
    which = np.digitize(np.abs(theta), bins_deg) - 1
    rows = []
    for i in range(len(bins_deg) - 1):
        sel = moving & (which == i)
        n = int(sel.sum())
        rows.append({"theta_lo_deg": bins_deg[i], "theta_hi_deg": bins_deg[i + 1], "n": n,
                     "p_destab": destab[sel].mean() if n else np.nan,
                     "p_corrective": corrective[sel].mean() if n else np.nan})
    return pd.DataFrame(rows)


def destab_falls(prob: pd.DataFrame, min_n: int = 200) -> bool:
    ok = prob[prob["n"] >= min_n]
    if len(ok) < 3:
        return False
    x = 0.5 * (ok["theta_lo_deg"] + ok["theta_hi_deg"])
    slope = np.polyfit(x, ok["p_destab"], 1)[0]
    return bool(slope < 0 and ok["p_destab"].iloc[-1] < ok["p_destab"].iloc[0])


def checks(table: pd.DataFrame, probs: dict[str, pd.DataFrame]) -> dict[str, bool]:
    out = {}
    for m in ORDERED:
        v = table.loc[list(synthetic.GROUP_NAMES), m].to_numpy()
        out[f"order Good < Medium < Bad: {m}"] = bool(v[0] < v[1] < v[2])
    rel = table / PAPER - 1.0
    for g in synthetic.GROUP_NAMES:
        out[f"{g}: every metric within ±{TOLERANCE:.0%} of the paper"] = bool((rel.loc[g].abs() <= TOLERANCE).all())
        out[f"{g}: P(destabilizing) falls as |θ| grows"] = destab_falls(probs[g])
    return out


def plot_probabilities(probs: dict[str, pd.DataFrame], path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(6, 4))
    colours = [s["color"] for s in figures.series_styles(len(probs))]
    for (g, p), colour in zip(probs.items(), colours):
        x = 0.5 * (p["theta_lo_deg"] + p["theta_hi_deg"])
        ax.plot(x, p["p_destab"], "-o", color=colour, label=f"{g}: destabilizing", markersize=3)
        ax.plot(x, p["p_corrective"], "--s", color=colour, label=f"{g}: corrective", markersize=3)
    ax.set_xlabel("|θ| (deg)")
    ax.set_ylabel(f"probability (0…1) among commands\nwith |d| ≥ {IDLE_ABS_D}")
    ax.set_ylim(0, 1)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title("Destabilizing vs corrective deflections (pyvip, solo)")
    fig.tight_layout()
    return figures.save(fig, path)


def mars_physics_label(p) -> str:
    """`name`: k_g and the device's limits in °/s² and °/s (the limits only where set)."""
    deg = 180.0 / np.pi
    parts = [f"k_g {p.k_gravity_rad_s2 * deg:.0f} °/s²"]
    if p.accel_limit_rad_s2 > 0:
        parts.append(f"|θ̈| ≤ {p.accel_limit_rad_s2 * deg:.0f} °/s²")
    if p.velocity_limit_rad_s > 0:
        parts.append(f"|θ̇| ≤ {p.velocity_limit_rad_s * deg:.0f} °/s")
    return f"`{p.name}`: " + ", ".join(parts)


def report(seed: int = 0, out_dir="outputs/reports", tracking_uri: str | None = None) -> dict:
    out = Path(out_dir)
    fig_dir = out / "population"
    fig_dir.mkdir(parents=True, exist_ok=True)
    logs = solo_logs(generate.PYVIP_PHYSICS, seed)
    table = group_table(logs)
    probs = {g: deflection_probabilities(f) for g, f in logs.items()}
    result = checks(table, probs)
    mars_logs = solo_logs(generate.MARS_PHYSICS, seed, duration_s=100.0)
    mars_table = group_table(mars_logs)[["crashes", "pct_destab", "mean_abs_theta_deg", "rms_omega_deg_s"]]
    mars_table["crashes_per_100_s"] = mars_table.pop("crashes") / 3.0

    figure_paths = [plots.phase_plot(f[f["trial"] < 3 * 3], fig_dir / f"phase_{g}.png",
                                     title=f"{g} (first 3 people, pyvip, 3 × 30 s each)")
                    for g, f in logs.items()]
    figure_paths.append(plot_probabilities(probs, fig_dir / "deflection_vs_theta.png"))

    rel = (table / PAPER - 1.0) * 100.0
    side = pd.concat({"synthetic": table, "paper": PAPER, "diff_%": rel}, axis=1)
    side = side.swaplevel(axis=1)[list(PAPER.columns)]
    side.columns = [f"{m} {k}" for m, k in side.columns]
    prob_lines = []
    for g, p in probs.items():
        prob_lines.append(f"**{g}**\n\n" + markdown(p.set_index("theta_lo_deg").round(3), digits=3))
    text = "\n\n".join([
        "# Synthetic population vs the paper (Table 1, MARS column)",
        f"Seed {seed}. Every MARS-population person (9 Good / 17 Medium / 8 Bad) solo in the VIP, "
        "pyvip physics, 3 × 30 s each; crashes summed over the 3 trials, other metrics 3-trial means, "
        "then averaged over the group's people.",
        markdown(side.T, digits=1),
        "## Checks\n\n" + "\n".join(f"- [{'x' if v else ' '}] {k}" for k, v in result.items()),
        f"## MARS physics ({mars_physics_label(generate.MARS_PHYSICS)}), same people, 3 × 100 s each\n\n"
        + markdown(mars_table, digits=1),
        f"## P(destabilizing) and P(corrective) vs |θ| (among commands, |d| ≥ {IDLE_ABS_D})\n\n" + "\n\n".join(prob_lines),
        "## Figures\n\n" + "\n".join(f"![{f.stem}](population/{f.name})" for f in figure_paths),
    ]) + "\n"
    md = out / "population.md"
    tmp = md.with_name(".population.md.tmp")
    tmp.write_text(text)
    os.replace(tmp, md)
    uri = tracking_uri or os.environ.get("MLFLOW_TRACKING_URI")
    if uri:
        _log_mlflow(uri, seed, table, result, [md, *figure_paths])
    return {"table": table, "checks": result, "mars": mars_table, "report": md, "figures": figure_paths}


def _log_mlflow(uri: str, seed: int, table: pd.DataFrame, result: dict, files) -> None:
    import mlflow

    from vip import tracking  # lazy: mlflow (~2.5 s), only with --tracking-uri; vip.report imports this module

    exp_id = tracking.prepare_store({"uri": uri, "experiment": "population"})  # tagged for the UI like the others
    with mlflow.start_run(experiment_id=exp_id, run_name=f"population_seed{seed}"):
        mlflow.log_param("seed", seed)
        for g, row in table.iterrows():
            mlflow.log_metrics({f"{g}.{k}": float(v) for k, v in row.items()})
        mlflow.log_metric("checks_passed", float(sum(result.values())))
        for f in files:
            mlflow.log_artifact(str(f))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="outputs/reports")
    ap.add_argument("--tracking-uri", default=None)
    args = ap.parse_args(argv)
    r = report(args.seed, args.out, args.tracking_uri)
    print(r["table"].round(1).to_string())
    for k, v in r["checks"].items():
        print(("PASS " if v else "FAIL ") + k)
    print(f"report: {r['report']}")


if __name__ == "__main__":
    main()
