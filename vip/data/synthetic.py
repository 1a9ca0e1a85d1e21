"""A synthetic disoriented human pilot: delayed, intermittent, noisy, drifting.

Why: the real MARS and VIP recordings are not shipped, yet every learned model is trained on
human joystick data. This controller produces data with the same qualitative signature
(Vimal et al.; paper Fig. 2-3): small intermittent pulses for Good people, long over-corrections
and many destabilizing deflections for Bad ones, positional drift for everybody.

The model, per pilot update (rate `sample_rate_hz`, step dt = 1/rate), for each trial:

1. Velocity sense.  ω_s = vel_gain·ω + N(0, vel_noise_deg_s) (deg/s → rad/s). The pilot sees
   ω_s and its own true position (for the weak anchor below) only `delay_s` later.
2. Position estimate (disorientation: no direct position sense). θ̂ integrates the delayed
   perceived velocity and drifts as a random walk:
       θ̂ ← θ̂ + ω_s(t−τ)·dt + drift_deg_sqrt_s·√dt·N(0,1) + (θ(t−τ) − θ̂)·dt/anchor_s
   `anchor_s` is the time constant of a weak residual orientation sense (long = more drift).
3. Prediction over the delay (predictive control; PD alone could not beat Insperger's critical
   delay √(2/a)): horizon h = predict_frac·τ, with an efference copy of the pilot's own recent
   deflections, e = efference_gain·g·Σ d·dt over the last τ:
       ω_p = ω_s(t−τ) + gravity_belief_rad_s2·θ̂·h + e,   θ_p = θ̂ + ω_p·h
4. Intermittent pulses. The wanted command u = −(kp·θ_p + kd·ω_p) is acted on only when the
   predicted state leaves the dead zone |u| > dead_zone and at least `refractory_s` passed since
   the last pulse onset: a pulse of amplitude u·(1 + amp_noise·N(0,1)) is held for
   pulse_s·LogNormal(0, pulse_sd_log) seconds, plus motor noise N(0, motor_noise) per update.
   Direction confusion: slow motion is near the motion-perception threshold, so with
   probability confusion·exp(−|ω_s(t−τ)|/confusion_speed_deg_s) a pulse goes the wrong way
   (the source of most destabilizing deflections near upright; it fades at large |θ|, where
   the motion is fast, so P(destabilizing) falls with |θ| as in the paper's Fig. 3).
   Between pulses the hand rests: clip(feedthrough_s·ω, ±0.015) + N(0, tremor). The first term is
   biodynamic feedthrough (the rolling body drags the hand, and so the stick, along with the
   motion: a small deflection in the direction of ω, i.e. destabilizing whenever θ and ω share
   a sign); the second a small tremor. Saturation ±saturation.

Per-person parameters are drawn around the group means of `GROUPS` (each parameter: a
log-normal spread `spread` around its mean, seeded by (population seed, group, person)); the
same table and its units are in conf/pilot/human_*.yaml. The group means were tuned so that, in
the pyvip physics, the groups reproduce the paper's Table 1 MARS column (see
`python -m vip.data.calibration`). They come from a search against Table 1, not from a
physiological fit, and differ mainly in over-correction: Good people use small gains and short
pulses (kp 0.87, 0.15 s), Bad people twice the gain, longer pulses and a long refractory period
(kp 1.73, 0.19 s, 0.33 s) with more feedthrough; Medium people have the longest delay (0.28 s)
and the most direction confusion. The per-person spread is small (`SPREAD`) so that behaviour
separates the groups (as the real proficiency clusters do).

Policy protocol: a stateful batch policy. Run-time randomness (sensor, drift, motor noise,
pulse lengths) comes only from the per-trial generators given to `reset()`, drawn in blocks of
`NOISE_BLOCK` updates per trial, so equal seeds give equal numbers whatever the batch size.
Trial rows can belong to different people (`people[r]` = person of row r), so a whole
population runs as one batch.
"""
from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np
from scipy.special import ndtr

from vip.sim.policy import OMEGA, THETA, window_samples

GROUP_NAMES = ("good", "medium", "bad")
LEVEL_OF_GROUP = {"good": "Good", "medium": "Medium", "bad": "Bad"}
NOISE_BLOCK = 256
FEEDTHROUGH_MAX = 0.015  # a braced hand: the motion drags the stick by at most this much (below
#                         the 0.02 idle threshold of the MARS analysis code: not a "command")
N_NOISE = 7  # sensor, drift, amplitude, pulse length, motor, tremor, direction confusion


@dataclass(frozen=True)
class PersonParams:
    """One synthetic person (units in the names; deflections dimensionless)."""

    delay_s: float = 0.25
    vel_gain: float = 1.0
    vel_noise_deg_s: float = 8.0
    drift_deg_sqrt_s: float = 4.0
    anchor_s: float = 2.0
    predict_frac: float = 1.0
    efference_gain: float = 1.0
    gravity_belief_rad_s2: float = 7.35
    joystick_belief_rad_s2: float = 20.0
    kp: float = 0.6
    kd: float = 0.25
    dead_zone: float = 0.05
    refractory_s: float = 0.25
    pulse_s: float = 0.15
    pulse_sd_log: float = 0.3
    amp_noise: float = 0.2
    motor_noise: float = 0.02
    tremor: float = 0.005
    saturation: float = 1.0
    confusion: float = 0.05
    confusion_speed_deg_s: float = 30.0
    feedthrough_s: float = 0.0


# Group means (the generator's "true" proficiency classes). Tuned in the pyvip physics.
GROUPS: dict[str, PersonParams] = {
    "good": PersonParams(
        delay_s=0.21, vel_noise_deg_s=5.961, drift_deg_sqrt_s=4.554, anchor_s=2.5, predict_frac=0.47,
        efference_gain=0.564, kp=0.866, kd=0.229, dead_zone=0.04, refractory_s=0.121, pulse_s=0.154,
        amp_noise=0.114, tremor=0.026, confusion=0.222, confusion_speed_deg_s=37.404,
        feedthrough_s=0.037),
    "medium": PersonParams(
        delay_s=0.28, vel_noise_deg_s=5.778, drift_deg_sqrt_s=5.963, anchor_s=1.961,
        predict_frac=0.975, efference_gain=0.604, kp=1.439, kd=0.512, dead_zone=0.102,
        refractory_s=0.119, pulse_s=0.09, amp_noise=0.289, tremor=0.014, confusion=0.29,
        confusion_speed_deg_s=15.688, feedthrough_s=0.079),
    "bad": PersonParams(
        delay_s=0.227, vel_noise_deg_s=2.728, drift_deg_sqrt_s=3.715, anchor_s=0.769,
        predict_frac=0.982, efference_gain=0.802, kp=1.731, kd=0.4, dead_zone=0.042,
        refractory_s=0.328, pulse_s=0.194, amp_noise=0.124, tremor=0.007, confusion=0.058,
        confusion_speed_deg_s=61.022, feedthrough_s=0.071),
}
SPREAD = 0.06  # log-normal SD of every per-person parameter around its group mean (small
#                enough that behaviour separates the three groups: BGMM ARI ≥ 0.5)
# Parameters that are not spread (beliefs about the device, the saturation).
FIXED = ("gravity_belief_rad_s2", "joystick_belief_rad_s2", "saturation", "vel_gain")


def draw_person(group: str, index: int, seed: int = 0, spread: float | None = None,
                means: dict[str, PersonParams] | None = None) -> PersonParams:
    """Person `index` of `group`, from a generator seeded by (seed, group, index) only."""
    means = GROUPS if means is None else means
    spread = SPREAD if spread is None else spread
    g = GROUP_NAMES.index(group)
    rng = np.random.default_rng(np.random.SeedSequence(entropy=int(seed), spawn_key=(g, int(index))))
    base = means[group]
    values = {}
    for f in fields(PersonParams):
        mean = getattr(base, f.name)
        z = rng.standard_normal()  # always drawn, so adding a fixed field does not reshuffle others
        values[f.name] = mean if f.name in FIXED or mean == 0 else float(mean * np.exp(spread * z))
    values["predict_frac"] = min(values["predict_frac"], 1.2)
    values["confusion"] = min(values["confusion"], 0.9)
    return PersonParams(**values)


class SyntheticHuman:
    """Batch Policy running one synthetic person per trial row (see module docstring)."""

    window_s = 0.0
    future_s = 0.0

    def __init__(self, people: list[PersonParams], trials_per_person: int | None = None,
                 sample_rate_hz: float = 50.0, name: str = "human"):
        self.people = list(people)
        self.trials_per_person = trials_per_person
        self.sample_rate_hz = float(sample_rate_hz)
        self.name = name
        self.window_samples = window_samples(self.window_s, self.sample_rate_hz)
        self.dt = 1.0 / self.sample_rate_hz

    # -- per-row parameter arrays -------------------------------------------------------------
    def _person_of_row(self, n_trials: int) -> np.ndarray:
        if len(self.people) == 1:
            return np.zeros(n_trials, dtype=int)
        if self.trials_per_person is None:
            if n_trials != len(self.people):
                raise ValueError(f"{n_trials} trials for {len(self.people)} people: give trials_per_person")
            return np.arange(n_trials)
        person = np.arange(n_trials) // self.trials_per_person
        if person[-1] >= len(self.people):
            raise ValueError(f"{n_trials} trials exceed {len(self.people)} people × {self.trials_per_person}")
        return person

    def reset(self, n_trials: int, rngs: list[np.random.Generator]) -> None:
        if len(rngs) != n_trials:
            raise ValueError("one generator per trial is required")
        self.rngs = rngs
        who = self._person_of_row(n_trials)
        p = {f.name: np.array([getattr(self.people[i], f.name) for i in who], float)
             for f in fields(PersonParams)}
        self.p = p
        self.n_delay = np.maximum(1, np.round(p["delay_s"] * self.sample_rate_hz)).astype(int)
        self.n_refr = np.maximum(1, np.round(p["refractory_s"] * self.sample_rate_hz)).astype(int)
        self.L = int(self.n_delay.max()) + 1
        B = n_trials
        self.ring_w = np.zeros((B, self.L))
        self.ring_th = np.zeros((B, self.L))
        self.ring_d = np.zeros((B, self.L))
        self.cursor = np.zeros(B, dtype=int)
        self.theta_hat = np.zeros(B)
        self.eff_sum = np.zeros(B)
        self.pulse_left = np.zeros(B, dtype=int)
        self.pulse_amp = np.zeros(B)
        self.since_onset = np.zeros(B, dtype=int)
        self.fresh = np.ones(B, dtype=bool)
        self.noise = np.zeros((B, NOISE_BLOCK, N_NOISE))
        self.noise_pos = np.full(B, NOISE_BLOCK, dtype=int)

    def on_crash(self, rows: np.ndarray) -> None:
        self.fresh[rows] = True

    def _draw(self, rows: np.ndarray) -> np.ndarray:
        empty = rows[self.noise_pos[rows] >= NOISE_BLOCK]
        for r in empty:
            self.noise[r] = self.rngs[r].standard_normal((NOISE_BLOCK, N_NOISE))
        self.noise_pos[empty] = 0
        z = self.noise[rows, self.noise_pos[rows]]
        self.noise_pos[rows] += 1
        return z

    def act(self, window: np.ndarray, rows: np.ndarray) -> np.ndarray:
        rows = np.asarray(rows)
        p = {k: v[rows] for k, v in self.p.items()}
        dt = self.dt
        theta = window[:, -1, THETA]
        omega = window[:, -1, OMEGA]
        z = self._draw(rows)

        fresh = self.fresh[rows]
        if fresh.any():  # a trial start or reset: the pilot knows the reset state
            fr = rows[fresh]
            self.ring_w[fr] = (p["vel_gain"] * omega)[fresh, None]
            self.ring_th[fr] = theta[fresh, None]
            self.ring_d[fr] = 0.0
            self.theta_hat[fr] = theta[fresh]
            self.eff_sum[fr] = 0.0
            self.pulse_left[fr] = 0
            self.since_onset[fr] = 1 << 20
            self.fresh[fr] = False

        # 1. sense (delayed)
        k = self.cursor[rows]
        slot = k % self.L
        self.ring_w[rows, slot] = p["vel_gain"] * omega + np.radians(p["vel_noise_deg_s"]) * z[:, 0]
        self.ring_th[rows, slot] = theta
        old = (k - self.n_delay[rows]) % self.L
        w_del = self.ring_w[rows, old]
        th_del = self.ring_th[rows, old]
        # 2. drifting position estimate
        th_hat = self.theta_hat[rows]
        th_hat = (th_hat + w_del * dt + np.radians(p["drift_deg_sqrt_s"]) * np.sqrt(dt) * z[:, 1]
                  + (th_del - th_hat) * dt / p["anchor_s"])
        self.theta_hat[rows] = th_hat
        # 3. prediction over the delay with an efference copy of own deflections
        h = p["predict_frac"] * p["delay_s"]
        eff = p["efference_gain"] * p["joystick_belief_rad_s2"] * self.eff_sum[rows] * dt
        w_p = w_del + p["gravity_belief_rad_s2"] * th_hat * h + eff
        th_p = th_hat + w_p * h
        u = -(p["kp"] * th_p + p["kd"] * w_p)
        # 4. intermittent pulses
        left = self.pulse_left[rows]
        since = self.since_onset[rows]
        active = left > 0
        start = ~active & (since >= self.n_refr[rows]) & (np.abs(u) > p["dead_zone"])
        # direction confusion: slow motion is ambiguous, so a pulse is sometimes sent the wrong way
        p_flip = p["confusion"] * np.exp(-np.abs(np.degrees(w_del)) / p["confusion_speed_deg_s"])
        flip = np.where(ndtr(z[:, 6]) < p_flip, -1.0, 1.0)
        amp = np.where(start, flip * u * (1.0 + p["amp_noise"] * z[:, 2]), self.pulse_amp[rows])
        amp = np.clip(amp, -p["saturation"], p["saturation"])
        n_pulse = np.maximum(1, np.round(p["pulse_s"] * np.exp(p["pulse_sd_log"] * z[:, 3])
                                         * self.sample_rate_hz)).astype(int)
        left = np.where(start, n_pulse, left)
        pulsing = left > 0
        drag = np.clip(p["feedthrough_s"] * omega, -FEEDTHROUGH_MAX, FEEDTHROUGH_MAX)
        rest = drag + p["tremor"] * z[:, 5]
        d = np.where(pulsing, amp + p["motor_noise"] * z[:, 4], rest)
        d = np.clip(d, -p["saturation"], p["saturation"])
        self.pulse_amp[rows] = amp
        self.pulse_left[rows] = np.where(pulsing, left - 1, 0)
        self.since_onset[rows] = np.where(start, 1, since + 1)
        # efference copy: running sum of own deflections over the last n_delay updates
        self.eff_sum[rows] += d - self.ring_d[rows, old]
        self.ring_d[rows, slot] = d
        self.cursor[rows] = k + 1
        return d


def human_pilot(group: str = "good", person: int = 0, seed: int = 0, sample_rate_hz: float = 50.0,
                name: str | None = None, **overrides) -> SyntheticHuman:
    """Pilot config target: person `person` of `group` in population `seed`, optionally with
    some parameters overridden (keyword = a PersonParams field)."""
    if group not in GROUP_NAMES:
        raise ValueError(f"group={group!r}: expected one of {', '.join(GROUP_NAMES)}")
    params = draw_person(group, person, seed)
    if overrides:
        params = replace(params, **overrides)
    return SyntheticHuman([params], sample_rate_hz=sample_rate_hz, name=name or f"human_{group}")


def population_pilot(people: list[PersonParams], trials_per_person: int, sample_rate_hz: float = 50.0,
                     name: str = "population") -> SyntheticHuman:
    """All trials of many people as one batch (row r belongs to person r // trials_per_person)."""
    return SyntheticHuman(people, trials_per_person=trials_per_person, sample_rate_hz=sample_rate_hz,
                          name=name)
