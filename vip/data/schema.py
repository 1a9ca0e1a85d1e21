"""Column contracts of the published human-performance files, and the names they encode.

One place says what every file the study reads looks like, so the loaders validate against it
and the synthetic generator writes exactly it (a real file can replace a synthetic one with no
other change).

MARS raw file (`data_all.csv`, Wang et al. 2022; 50 Hz; one row per logged sample):
    seconds          trial time (s), increasing inside a trial
    trialPhase       1 = pre-trial / reset, 3 = balancing, 4 = crash
    currentPosRoll   θ in degrees (0 = direction of balance)
    currentVelRoll   ω in deg/s
    calculated_vel   a velocity recomputed by the device software (deg/s; not used)
    joystickX        deflection in [−1, 1] with the sign OPPOSITE to the VIP's (d = −joystickX)
    peopleName       day prefix + participant id, e.g. `1_co_P13`; 7-character names carry a
                     trailing slash (`2_rf_P8/`): the name is the first 8 characters of the key
    peopleTrialKey   `<day>_<id>/<NN>_600back_Block<B>_trial_<NNN>.csv` (trial NN, block of 4)
MARS radians variant (`data_all_radians.csv`): seconds, trialPhase, currentPosRollRadians,
    currentVelRollRadians, joystickX (still the MARS sign), peopleName, peopleTrialKey.
VIP file (`vip_data_all.csv`, 200 Hz): the radians columns, joystickX already in the VIP sign,
    peopleName `S26`, peopleTrialKey `S26_T8`.
Proficiency files: `ppt_id, overall_proficiency` with values Good / Medium / Bad; MARS ids are
    `ss_P1` … (no day prefix), VIP ids `S19` ….
"""
from __future__ import annotations

import re
from dataclasses import dataclass

PHASE_RESET = 1
PHASE_BALANCE = 3
PHASE_CRASH = 4
PHASES = (PHASE_RESET, PHASE_BALANCE, PHASE_CRASH)

PROFICIENCY_COLUMNS = ("ppt_id", "overall_proficiency")
PROFICIENCY_LEVELS = ("Good", "Medium", "Bad")

# Columns of the tidy frame every loader returns (plus `proficiency` when a file is given).
TIDY_COLUMNS = ("subject", "day", "trial", "trial_key", "phase", "t_s", "theta_rad", "omega_rad_s", "d")


@dataclass(frozen=True)
class FileFormat:
    """Where θ, ω and d live in one file format and how to turn them into radians / VIP sign."""

    name: str
    columns: tuple[str, ...]
    theta_col: str
    omega_col: str
    degrees: bool          # θ and ω stored in degrees (else radians)
    joystick_sign: float   # d (VIP sign) = joystick_sign · joystickX

    @property
    def numeric_columns(self) -> tuple[str, ...]:
        return tuple(c for c in self.columns if c not in ("peopleName", "peopleTrialKey"))


MARS = FileFormat(
    "mars",
    ("seconds", "trialPhase", "currentPosRoll", "currentVelRoll", "calculated_vel", "joystickX",
     "peopleName", "peopleTrialKey"),
    "currentPosRoll", "currentVelRoll", degrees=True, joystick_sign=-1.0)
MARS_RADIANS = FileFormat(
    "mars_radians",
    ("seconds", "trialPhase", "currentPosRollRadians", "currentVelRollRadians", "joystickX",
     "peopleName", "peopleTrialKey"),
    "currentPosRollRadians", "currentVelRollRadians", degrees=False, joystick_sign=-1.0)
VIP = FileFormat(
    "vip",
    MARS_RADIANS.columns,
    "currentPosRollRadians", "currentVelRollRadians", degrees=False, joystick_sign=1.0)
FORMATS = {f.name: f for f in (MARS, MARS_RADIANS, VIP)}

_MARS_NAME = re.compile(r"^(\d+)_([^/]+)/?$")
_MARS_TRIAL = re.compile(r"trial_(\d+)")
_MARS_TRIAL_LEAD = re.compile(r"/(\d+)_")
_VIP_TRIAL = re.compile(r"_T(\d+)$")


def mars_trial_key(day: int, ppt_id: str, trial: int) -> str:
    """`1_ss_P1/12_600back_Block3_trial_012.csv` (blocks of 4 trials, numbered from 1)."""
    block = (trial - 1) // 4 + 1
    return f"{day}_{ppt_id}/{trial:02d}_600back_Block{block}_trial_{trial:03d}.csv"


def mars_people_name(trial_key: str) -> str:
    """The real file's peopleName is the key's first 8 characters (`2_rf_P8/`, `1_co_P13`)."""
    return trial_key[:8]


def parse_mars_name(people_name: str) -> tuple[str, int] | None:
    """`1_co_P13` / `2_rf_P8/` → (`co_P13`, 1); None if it does not match."""
    m = _MARS_NAME.match(people_name)
    return (m.group(2), int(m.group(1))) if m else None


def parse_mars_trial(trial_key: str) -> int | None:
    m = _MARS_TRIAL.search(trial_key) or _MARS_TRIAL_LEAD.search(trial_key)
    return int(m.group(1)) if m else None


def vip_trial_key(ppt_id: str, trial: int) -> str:
    return f"{ppt_id}_T{trial}"


def parse_vip_trial(trial_key: str) -> int | None:
    m = _VIP_TRIAL.search(trial_key)
    return int(m.group(1)) if m else None
