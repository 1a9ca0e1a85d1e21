"""Per-person balance features and a Bayesian-GMM proficiency labelling (Vimal et al. 2020).

Why: the study trains on Good / Medium / Bad subsets; with real data the labels come from the
published file, with synthetic data they can be checked against the generator's truth. This
module derives the labels from behaviour alone and reports the agreement (adjusted Rand index).

Features per person, over its balancing (phase-3) rows, angles in degrees:
    sd_theta_deg       SD of θ
    crashes_per_100_s  phase-4 rows per 100 s of balancing
    mean_abs_omega     mean |ω| (deg/s)
    pct_destab         % of rows with a destabilizing deflection (vip.metrics definition)
    pct_anticip        % of rows with an anticipatory deflection (vip.metrics, paper variant)
    d_short, d_long    stabilogram-diffusion coefficients (Collins & De Luca 1993): θ's mean
                       square displacement <Δθ²>(Δt) over contiguous balancing segments, D = slope/2
                       of a least-squares line over Δt ∈ SHORT_S (short term) and LONG_S (long term)
    drift_rate         mean |d/dt| of θ smoothed by a DRIFT_WINDOW_S moving average (deg/s): the
                       slow positional drift characteristic of disorientation
The mixture: sklearn BayesianGaussianMixture, 3 components, diagonal covariances, on z-scored
features (log1p of the skewed ones); components are named Good / Medium / Bad by the mean z of
(crashes, destab, mean |ω|) of their members, lowest = Good.
"""
from __future__ import annotations

import numpy as np
import pandas as pd
from sklearn.metrics import adjusted_rand_score
from sklearn.mixture import BayesianGaussianMixture

from vip import metrics
from vip.data import loaders, schema

SHORT_S = (0.02, 0.2)
LONG_S = (1.0, 3.0)
DRIFT_WINDOW_S = 2.0
FEATURES = ("sd_theta_deg", "crashes_per_100_s", "mean_abs_omega", "pct_destab", "pct_anticip",
            "d_short", "d_long", "drift_rate")
LOG_FEATURES = ("crashes_per_100_s", "d_short", "d_long", "mean_abs_omega", "drift_rate")
SEVERITY = ("crashes_per_100_s", "pct_destab", "mean_abs_omega")


def _segments(frame: pd.DataFrame) -> np.ndarray:
    """Segment id per phase-3 row: a new segment at every trial change or non-balancing row."""
    bal = (frame["phase"] == schema.PHASE_BALANCE).to_numpy()
    key = frame["trial_key"].cat.codes.to_numpy() if hasattr(frame["trial_key"], "cat") else \
        pd.factorize(frame["trial_key"])[0]
    new = np.ones(len(frame), dtype=bool)
    new[1:] = (key[1:] != key[:-1]) | ~bal[:-1]
    return np.cumsum(new & bal) - 1  # only meaningful where bal


def diffusion(theta_deg: np.ndarray, seg: np.ndarray, rate_hz: float, lags_s) -> float:
    """D = ½ slope of <Δθ²> against Δt (deg²/s) over the lags in [lags_s[0], lags_s[1]]."""
    lags = np.unique(np.round(np.linspace(lags_s[0], lags_s[1], 8) * rate_hz).astype(int))
    lags = lags[lags >= 1]
    msd = []
    for k in lags:
        ok = seg[k:] == seg[:-k]
        dx = theta_deg[k:][ok] - theta_deg[:-k][ok]
        msd.append(np.mean(dx * dx) if dx.size else np.nan)
    msd = np.asarray(msd)
    good = np.isfinite(msd)
    if good.sum() < 2:
        return float("nan")
    return float(0.5 * np.polyfit(lags[good] / rate_hz, msd[good], 1)[0])


def drift_rate(theta_deg: np.ndarray, seg: np.ndarray, rate_hz: float) -> float:
    """Mean |slope| of θ's trailing moving average (deg/s), windows inside one segment only."""
    w = max(1, int(round(DRIFT_WINDOW_S * rate_hz)))
    if theta_deg.size <= w:
        return float("nan")
    c = np.concatenate([[0.0], np.cumsum(theta_deg)])
    ma = (c[w:] - c[:-w]) / w                      # window ending at row i = w−1 …
    ok_win = seg[w - 1:] == seg[: seg.size - w + 1]
    v = np.diff(ma) * rate_hz
    ok = ok_win[1:] & ok_win[:-1] & (seg[w:] == seg[w - 1:-1])
    return float(np.mean(np.abs(v[ok]))) if ok.any() else float("nan")


def person_features(frame: pd.DataFrame, rate_hz: float) -> pd.DataFrame:
    """One row per subject with the columns `FEATURES` (tidy loader frame in, see module doc)."""
    rows = {}
    for subject, f in frame.groupby("subject", observed=True, sort=True):
        f = f.reset_index(drop=True)
        seg_all = _segments(f)
        bal = (f["phase"] == schema.PHASE_BALANCE).to_numpy()
        b = f[bal]
        seg = seg_all[bal]
        th = np.degrees(b["theta_rad"].to_numpy())
        om = np.degrees(b["omega_rad_s"].to_numpy())
        d = b["d"].to_numpy()
        crashes = int((f["phase"] == schema.PHASE_CRASH).sum())
        rows[subject] = {
            "sd_theta_deg": float(th.std()),
            "crashes_per_100_s": 100.0 * crashes / (bal.sum() / rate_hz),
            "mean_abs_omega": float(np.abs(om).mean()),
            "pct_destab": 100.0 * float(metrics.destabilizing(th, om, d).mean()),
            "pct_anticip": 100.0 * float(metrics.anticipatory(th, om, d).mean()),
            "d_short": diffusion(th, seg, rate_hz, SHORT_S),
            "d_long": diffusion(th, seg, rate_hz, LONG_S),
            "drift_rate": drift_rate(th, seg, rate_hz),
        }
    out = pd.DataFrame.from_dict(rows, orient="index")[list(FEATURES)]
    out.index.name = "subject"
    return out


def label(features: pd.DataFrame, seed: int = 0) -> pd.Series:
    """Good / Medium / Bad per subject from a 3-component Bayesian Gaussian mixture."""
    x = features[list(FEATURES)].astype(float).copy()
    for c in LOG_FEATURES:
        x[c] = np.log1p(np.maximum(x[c], 0.0))
    x = x.fillna(x.median())
    z = (x - x.mean()) / x.std(ddof=0).replace(0.0, 1.0)
    gmm = BayesianGaussianMixture(n_components=3, covariance_type="diag", n_init=5, max_iter=1000,
                                  weight_concentration_prior=1.0, random_state=seed)
    comp = gmm.fit_predict(z.to_numpy())
    severity = z[list(SEVERITY)].mean(axis=1).to_numpy()
    used = np.unique(comp)
    order = used[np.argsort([severity[comp == c].mean() for c in used])]
    names = dict(zip(order, schema.PROFICIENCY_LEVELS if len(order) == 3 else
                     ("Good", "Bad") if len(order) == 2 else ("Medium",)))
    return pd.Series([names[c] for c in comp], index=features.index, name="bgmm_proficiency")


def agreement(predicted: pd.Series, truth: pd.Series) -> float:
    """Adjusted Rand index between two labellings of the same subjects (1 = identical split)."""
    truth = truth.reindex(predicted.index)
    return float(adjusted_rand_score(truth.to_numpy(), predicted.to_numpy()))


def main(argv=None) -> None:
    """`python -m vip.data.proficiency DATA PROFICIENCY [--rate-hz 50] [--format mars]`."""
    import argparse

    ap = argparse.ArgumentParser(description="BGMM proficiency labels and their ARI vs a proficiency file")
    ap.add_argument("data")
    ap.add_argument("proficiency")
    ap.add_argument("--rate-hz", type=float, default=50.0)
    ap.add_argument("--format", default=None)
    args = ap.parse_args(argv)
    try:
        frame = loaders.load(args.data, fmt=args.format)
        truth = loaders.load_proficiency(args.proficiency)
    except loaders.DataError as e:
        from vip.cli import fail  # lazy: the error path only (vip.cli loads the cell configs)

        fail("vip.data.proficiency", str(e))
    feats = person_features(frame, args.rate_hz)
    pred = label(feats)
    print(pd.concat([feats.round(2), pred, truth.reindex(feats.index).rename("file")], axis=1).to_string())
    print(f"ARI = {agreement(pred, truth):.3f}")


if __name__ == "__main__":
    main()
