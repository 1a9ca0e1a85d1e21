"""Solo flights: the pilot selection's measurements of zoo models, twins and synthetic people.

Why a module of its own: the selection flies a few hundred independent batches (every zoo model,
every candidate at every sampling spread, every VIP twin). Each flight's trials are seeded by
trial index (`vip.sim.engine.trial_generators`), so flights can run in worker processes and give
the same numbers as one after another in a single process; `SoloFlights(n_jobs=2)` spreads them
over two cores, the twins of each core in one engine loop (`fly_twins`). A twin flies on the
runtime `inference` names (the cells' `inference` section: ONNX Runtime by default), so the
selection measures each twin as the grid flies it, and 2–3× faster than on torch eager for the
recurrent networks (README, Benchmarks).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from vip import metrics
from vip.data.synthetic import population_pilot
from vip.models.threads import one_torch_thread
from vip.policies.dl import DLPolicy
from vip.policies.inference import Inference
from vip.sim.engine import TrialParams, simulate, simulate_cells

FEATURES = ("crashes", "pct_destab", "mean_abs_theta_deg", "sd_theta_deg", "mean_abs_omega_deg_s",
            "sd_omega_deg_s", "rms_omega_deg_s", "mean_abs_d")


def _features(log) -> dict:
    """A solo log's FEATURES (crashes summed over the trials, the rest averaged)."""
    cell = metrics.aggregate(metrics.per_trial(log.to_frame()))
    return {k: cell[k] for k in FEATURES}


def fly(policy, physics, n_trials: int, duration_s: float, seed: int) -> dict:
    """Solo metrics of one pilot (crashes summed over the trials, the rest averaged)."""
    return _features(simulate(physics, TrialParams(n_trials=n_trials, duration_s=duration_s, seed=seed), policy))


def fly_people(people, physics, n_trials: int, duration_s: float, seed: int, rate_hz: float = 50.0) -> pd.DataFrame:
    """Per-person solo metrics of synthetic people (one batch: n_trials trials per person)."""
    pilot = population_pilot(people, trials_per_person=n_trials, sample_rate_hz=rate_hz)
    log = simulate(physics, TrialParams(n_trials=n_trials * len(people), duration_s=duration_s, seed=seed), pilot)
    per = metrics.per_trial(log.to_frame())
    per["person"] = np.arange(len(per)) // n_trials
    agg = {k: ("sum" if k == "crashes" else "mean") for k in FEATURES}
    return per.groupby("person")[list(FEATURES)].agg(agg)


def fly_twins(jobs: list[tuple], inference: Inference | None, physics, n_trials: int, duration_s: float,
              seed: int) -> list[dict]:
    """Each (torch module, name, spread) of `jobs` flown solo as a sampling twin, on `inference`'s
    runtime for its architecture (None: torch eager); one torch thread, as workers share cores.

    All of them in one engine loop (`simulate_cells`, one cell per twin): each twin's network is
    still called on its own cell's n_trials rows, with those trials' own generators, so every
    twin's numbers are those it gets flown alone, while the loop's per-step work (physics, log,
    gates: ~1 s per 30-s flight, as much as a small network's calls) is paid once."""
    one_torch_thread()
    twins = []
    for module, name, spread in jobs:
        twin = DLPolicy(module, name, stochastic=True, spread=spread)
        if inference is not None:
            twin.use_runtime(inference)
        twins.append(twin)
    trial = TrialParams(n_trials=n_trials, duration_s=duration_s, seed=seed)
    return [_features(log) for log in simulate_cells(physics, trial, twins, [None] * len(twins))]


@dataclass(frozen=True)
class SoloFlights:
    """The trials every flight of a selection shares, and how many processes fly them."""

    physics: object
    n_trials: int
    duration_s: float
    seed: int
    n_jobs: int = 1
    inference: Inference | None = None  # the twins' runtime (None: torch eager)

    def _map(self, fn, tasks: list[tuple]) -> list:
        args = (self.physics, self.n_trials, self.duration_s, self.seed)
        if self.n_jobs <= 1 or len(tasks) < 2:
            return [fn(*t, *args) for t in tasks]
        from joblib import Parallel, delayed

        return Parallel(n_jobs=min(self.n_jobs, len(tasks)), backend="loky")(delayed(fn)(*t, *args) for t in tasks)

    def twins(self, jobs: list[tuple]) -> list[dict]:
        """Solo features of each (torch module, name, spread) in `jobs`, in order: one engine loop
        per worker (`fly_twins`), the jobs dealt round-robin so that each gets a like mix of
        architectures (the zoo's names sort by architecture)."""
        if not jobs:
            return []
        n = max(1, min(self.n_jobs, len(jobs)))
        flown = self._map(fly_twins, [(jobs[w::n], self.inference) for w in range(n)])
        out = [None] * len(jobs)
        for w, features in enumerate(flown):
            out[w::n] = features
        return out

    def people(self, groups: list) -> list[pd.DataFrame]:
        """Per-person solo metrics of each list of synthetic people in `groups`, in order."""
        return self._map(fly_people, [(people,) for people in groups])
