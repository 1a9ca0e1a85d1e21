"""Write the synthetic human population as the published files (`python -m vip.data.generate`).

Why: the study's learners need MARS- and VIP-format recordings; the real ones cannot be
downloaded here. The generator writes exactly the published layouts (`vip.data.schema`), so a
real `data_all.csv` can replace the synthetic one with no other change.

MARS file: 34 people (9 Good / 17 Medium / 8 Bad, the real id numbers of each group), 2 days
× 20 trials × 100 s of balancing, `mars_device` physics (the MARS with its control box's
acceleration and velocity limits) simulated at 200 Hz and logged at 50 Hz. Each
trial starts with `pre_trial_s` of phase-1 rows at the initial state; each crash is logged as one
phase-4 row (the beyond-boundary state) followed by `reset_s` of phase-1 rows at the reset
state, then balancing (phase 3) resumes; `seconds` runs on through reset rows.
VIP file: 31 people `S1…S31` (10 / 11 / 10, the real VIP ids of each group where known), 12 ×
30 s, `pyvip` physics logged at 200 Hz; one phase-1 row at the start and after every crash
(REF's extra reset row), the crash step itself as phase 4.

Everything is simulated in one batch of all trials with `vip.sim.physics.step` and the
`SyntheticHuman` policy; trial i's initial state, resets and the pilot's noise come from
`vip.sim.engine.trial_generators(seed, i)`, so equal seeds give identical files. Files are
written to a temporary name and renamed when complete.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import hydra
import numpy as np
import pyarrow as pa
from omegaconf import DictConfig, OmegaConf

from vip.config import physics_from
from vip.data import loaders, schema, synthetic
from vip.sim.policy import D, DESTAB, OMEGA, THETA
from vip.sim import physics
from vip.sim.engine import trial_generators

# The MARS-format file is flown on the device with its control box's kinematic limits
# (conf/physics/mars_device.yaml): without them a fall from an ordinary state ends inside 0.8 s
# and crashes cannot be seen coming, unlike in the real MARS data.
MARS_PHYSICS = physics_from("mars_device")
PYVIP_PHYSICS = physics.PhysicsParams()

MARS_GOOD = (3, 7, 8, 10, 16, 18, 25, 26, 29)
MARS_BAD = (9, 11, 14, 15, 17, 28, 31, 34)
MARS_KNOWN_INITIALS = {1: "ss", 7: "rv", 8: "rf", 11: "xz", 13: "co", 20: "xm", 34: "ec"}
VIP_KNOWN = {"good": (19, 26, 14), "medium": (3, 10), "bad": (12, 7, 21)}
VIP_GROUP_SIZES = {"good": 10, "medium": 11, "bad": 10}
VIP_PERSON_OFFSET = 1000  # VIP people are other people than the MARS ones, same group means


@dataclass(frozen=True)
class Person:
    ppt_id: str
    group: str
    index: int  # index within its group in the population stream (for draw_person)


def mars_people(n_per_group: dict[str, int] | None = None) -> list[Person]:
    """The 34 MARS ids (`ss_P1` …) with their real groups; a smaller population keeps the first
    n ids of each group."""
    rng = np.random.default_rng(20220211)  # fixed: ids do not depend on the population seed
    letters = np.array(list("abcdefghijklmnopqrstuvwxyz"))
    people, counts = [], {g: 0 for g in synthetic.GROUP_NAMES}
    for n in range(1, 35):
        initials = "".join(rng.choice(letters, 2))
        initials = MARS_KNOWN_INITIALS.get(n, initials)
        group = "good" if n in MARS_GOOD else "bad" if n in MARS_BAD else "medium"
        people.append(Person(f"{initials}_P{n}", group, counts[group]))
        counts[group] += 1
    if n_per_group is not None:
        people = [p for p in people if p.index < n_per_group[p.group]]
    return people


def vip_people(n_per_group: dict[str, int] | None = None) -> list[Person]:
    """`S1…S31`, tertiles 10 / 11 / 10; the real VIP ids keep their real groups (S34 is outside
    S1…S31, so Medium has two known ids)."""
    known = {n: g for g, ns in VIP_KNOWN.items() for n in ns}
    rest = [n for n in range(1, 32) if n not in known]
    order = np.random.default_rng(31).permutation(rest)
    need = {g: VIP_GROUP_SIZES[g] - len(VIP_KNOWN[g]) for g in synthetic.GROUP_NAMES}
    it = iter(order.tolist())
    for g in synthetic.GROUP_NAMES:
        for _ in range(need[g]):
            known[next(it)] = g
    people, counts = [], {g: 0 for g in synthetic.GROUP_NAMES}
    for n in range(1, 32):
        g = known[n]
        people.append(Person(f"S{n}", g, VIP_PERSON_OFFSET + counts[g]))
        counts[g] += 1
    if n_per_group is not None:
        people = [p for p in people if p.index - VIP_PERSON_OFFSET < n_per_group[p.group]]
    return people


@dataclass
class Logged:
    """Samples every `log_every` physics steps; crash_* hold the crash that happened just before
    sample k (the beyond-boundary state) and reset_theta the state it was reset to."""

    theta: np.ndarray
    omega: np.ndarray
    d: np.ndarray
    crashed: np.ndarray
    crash_theta: np.ndarray
    crash_omega: np.ndarray
    reset_theta: np.ndarray


def simulate_logged(p: physics.PhysicsParams, pilot, n_trials: int, duration_s: float, seed: int,
                    log_every: int, first_trial: int = 0, progress=None) -> Logged:
    """Pilot alone, all trials in lockstep, keeping only every `log_every`-th state (memory ∝
    logged samples, not physics steps)."""
    B = n_trials
    N = int(round(duration_s / p.dt_s))
    K = N // log_every
    gens = [trial_generators(seed, first_trial + i) for i in range(B)]
    theta = np.array([physics.draw_reset_theta(p, g["engine"]) for g in gens])
    omega = np.zeros(B)
    pilot.reset(B, [g["pilot"] for g in gens])
    every = max(1, int(round(1.0 / (pilot.sample_rate_hz * p.dt_s))))
    rows = np.arange(B)
    window = np.zeros((B, 1, 4))
    d = np.zeros(B)
    last_d = np.zeros(B)
    last_destab = np.zeros(B)
    out = Logged(*(np.zeros((B, K)) for _ in range(3)), np.zeros((B, K), bool),
                 *(np.zeros((B, K)) for _ in range(3)))
    for n in range(K * log_every):
        if n % every == 0:
            window[:, 0, THETA], window[:, 0, OMEGA] = theta, omega
            window[:, 0, D], window[:, 0, DESTAB] = last_d, last_destab
            d = np.clip(pilot.act(window, rows), -1.0, 1.0)
        if n % log_every == 0:
            k = n // log_every
            out.theta[:, k], out.omega[:, k], out.d[:, k] = theta, omega, d
            if progress is not None and k % 500 == 0:
                progress(500 if k else 0)
        destab = physics.is_destabilizing(theta, omega, d)
        theta, omega, crashed = physics.step(p, theta, omega, d)
        last_d, last_destab = d, destab.astype(float)
        if crashed.any():
            c = np.flatnonzero(crashed)
            k = n // log_every + 1
            if k < K:
                out.crashed[c, k] = True
                out.crash_theta[c, k], out.crash_omega[c, k] = theta[c], omega[c]
            theta = theta.copy()
            theta[c] = [physics.draw_reset_theta(p, gens[i]["engine"]) for i in c]
            omega[c] = 0.0
            last_d[c] = 0.0
            last_destab[c] = 0.0
            if k < K:
                out.reset_theta[c, k] = theta[c]
            pilot.on_crash(c)
    return out


def expand_rows(log: Logged, b: int, pre_rows: int, reset_rows: int) -> dict[str, np.ndarray]:
    """Trial b's logged samples → file rows with phases (pre-trial, crash and reset rows)."""
    K = log.theta.shape[1]
    extra = np.where(log.crashed[b], 1 + reset_rows, 0)
    extra[0] += pre_rows
    counts = 1 + extra
    src = np.repeat(np.arange(K), counts)
    end = np.cumsum(counts)
    j = np.arange(src.size) - np.repeat(end - counts, counts)   # position inside the block
    last = j == counts[src] - 1
    theta, omega, d = log.theta[b, src], log.omega[b, src], log.d[b, src]
    phase = np.full(src.size, schema.PHASE_BALANCE, np.int8)
    pre = (src == 0) & (j < pre_rows)
    base = np.where(src == 0, pre_rows, 0)
    crash = ~last & ~pre & (j == base)
    reset = ~last & ~pre & ~crash
    phase[pre | reset] = schema.PHASE_RESET
    phase[crash] = schema.PHASE_CRASH
    theta = np.where(crash, log.crash_theta[b, src], np.where(reset, log.reset_theta[b, src], theta))
    omega = np.where(crash, log.crash_omega[b, src], np.where(reset | pre, 0.0, omega))
    d = np.where(last, d, 0.0)
    return {"phase": phase, "theta_rad": theta, "omega_rad_s": omega, "d": d}


def write_population(path, fmt: schema.FileFormat, log: Logged, keys: list[str], names: list[str],
                     rate_hz: float, pre_rows: int, reset_rows: int) -> Path:
    """Stream every trial of `log` to `path` in format `fmt` (temp file, renamed at the end)."""
    w = loaders.CsvWriter(path, fmt)
    try:
        for b, (key, name) in enumerate(zip(keys, names)):
            r = expand_rows(log, b, pre_rows, reset_rows)
            n = r["phase"].size
            t_s = np.arange(n) / rate_hz
            cols = {"seconds": t_s, "trialPhase": r["phase"]}
            if fmt.degrees:
                pos, vel = np.degrees(r["theta_rad"]), np.degrees(r["omega_rad_s"])
                cols[fmt.theta_col], cols[fmt.omega_col] = pos, vel
                cols["calculated_vel"] = loaders.calculated_velocity(t_s, pos, np.zeros(n, np.int8))
            else:
                cols[fmt.theta_col], cols[fmt.omega_col] = r["theta_rad"], r["omega_rad_s"]
            cols["joystickX"] = fmt.joystick_sign * r["d"] + 0.0  # no "-0"
            zeros = pa.array(np.zeros(n, np.int32))
            cols["peopleName"] = pa.DictionaryArray.from_arrays(zeros, pa.array([name]))
            cols["peopleTrialKey"] = pa.DictionaryArray.from_arrays(zeros, pa.array([key]))
            w.write(pa.table({c: cols[c] for c in fmt.columns}))
    except BaseException:
        w.abort()
        raise
    return w.close()


def _bar(total: int, desc: str):
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return None, lambda: None
    bar = tqdm(total=total, desc=desc, unit="sample", leave=False, mininterval=0.5)
    return bar.update, bar.close


def generate_mars(out_dir, seed: int, n_per_group: dict | None, days: int, trials_per_day: int,
                  duration_s: float, pre_trial_s: float, reset_s: float, pilot_rate_hz: float,
                  physics_params: physics.PhysicsParams = MARS_PHYSICS) -> dict:
    people = mars_people(n_per_group)
    n_trials = days * trials_per_day
    params = [synthetic.draw_person(p.group, p.index, seed) for p in people]
    pilot = synthetic.population_pilot(params, n_trials, sample_rate_hz=pilot_rate_hz, name="mars_population")
    rate_hz, p = 50.0, physics_params
    log_every = int(round(1.0 / (rate_hz * p.dt_s)))
    K = int(round(duration_s / p.dt_s)) // log_every
    update, close = _bar(K, "MARS population")
    log = simulate_logged(p, pilot, len(people) * n_trials, duration_s, seed, log_every, progress=update)
    close()
    keys = [schema.mars_trial_key(day, pp.ppt_id, t) for pp in people
            for day in range(1, days + 1) for t in range(1, trials_per_day + 1)]
    names = [schema.mars_people_name(k) for k in keys]
    out = Path(out_dir) / "mars"
    data = write_population(out / "data_all.csv", schema.MARS, log, keys, names, rate_hz,
                            int(round(pre_trial_s * rate_hz)), int(round(reset_s * rate_hz)))
    prof = loaders.write_proficiency({pp.ppt_id: synthetic.LEVEL_OF_GROUP[pp.group] for pp in people},
                                     out / "overall_proficiency.csv")
    return {"data": data, "proficiency": prof, "trials": len(keys), "crashes": int(log.crashed.sum())}


def generate_vip(out_dir, seed: int, n_per_group: dict | None, trials: int, duration_s: float,
                 pilot_rate_hz: float) -> dict:
    people = vip_people(n_per_group)
    params = [synthetic.draw_person(p.group, p.index, seed) for p in people]
    pilot = synthetic.population_pilot(params, trials, sample_rate_hz=pilot_rate_hz, name="vip_population")
    p = PYVIP_PHYSICS
    K = int(round(duration_s / p.dt_s))
    update, close = _bar(K, "VIP population")
    log = simulate_logged(p, pilot, len(people) * trials, duration_s, seed, 1,
                          first_trial=1 << 20, progress=update)
    close()
    keys = [schema.vip_trial_key(pp.ppt_id, t) for pp in people for t in range(1, trials + 1)]
    names = [pp.ppt_id for pp in people for _ in range(trials)]
    out = Path(out_dir) / "vip"
    data = write_population(out / "vip_data_all.csv", schema.VIP, log, keys, names, 1.0 / p.dt_s, 1, 1)
    prof = loaders.write_proficiency({pp.ppt_id: synthetic.LEVEL_OF_GROUP[pp.group] for pp in people},
                                     out / "vip_overall_proficiency.csv")
    return {"data": data, "proficiency": prof, "trials": len(keys), "crashes": int(log.crashed.sum())}


def generate(cfg) -> dict:
    """Both files for config `cfg` (keys of conf/generate.yaml); returns what was written."""
    size = cfg.sizes[cfg.size]
    mars, vip = size.mars, size.vip
    mars_physics = MARS_PHYSICS
    if cfg.get("mars_physics") is not None:
        mars_physics = physics_from(OmegaConf.to_container(cfg.mars_physics, resolve=True))
    t0 = time.perf_counter()
    out = {
        "mars": generate_mars(cfg.out_dir, int(cfg.seed), dict(mars.people) if mars.people else None,
                              int(mars.days), int(mars.trials_per_day), float(mars.duration_s),
                              float(mars.pre_trial_s), float(mars.reset_s), float(cfg.pilot_rate_hz),
                              mars_physics),
        "vip": generate_vip(cfg.out_dir, int(cfg.seed), dict(vip.people) if vip.people else None,
                            int(vip.trials), float(vip.duration_s), float(cfg.pilot_rate_hz)),
    }
    out["wall_s"] = time.perf_counter() - t0
    return out


@hydra.main(version_base=None, config_path="../../conf", config_name="generate")
def main(cfg: DictConfig) -> None:
    from vip.cli import fail  # lazy: the command line's error path only (vip.cli loads the cell configs)

    if cfg.size not in cfg.sizes:
        fail("vip.data.generate", f"size={cfg.size!r} is invalid: expected one of {', '.join(cfg.sizes)}")
    try:
        Path(cfg.out_dir).mkdir(parents=True, exist_ok=True)  # before minutes of simulation, not after
        out = generate(cfg)
    except OSError as e:
        fail("vip.data.generate", f"out_dir={str(cfg.out_dir)!r} is invalid: {e.strerror}: {e.filename}")
    for name in ("mars", "vip"):
        r = out[name]
        print(f"{name}: {r['data']} ({r['trials']} trials, {r['crashes']} crashes), {r['proficiency']}")
    print(f"generated in {out['wall_s']:.1f} s")


if __name__ == "__main__":
    main()
