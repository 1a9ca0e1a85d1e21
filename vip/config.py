"""Validated run configuration: the composed Hydra config → typed, checked objects.

Every check happens before any simulation or tracking, and a failure is one line naming the
field, the value given and what is allowed (`ConfigError`).

A job whose `assistants` and/or `pilots` is a list of options is a *cell group*
(`group_members`): each of its cells is the config composed from the job's overrides with
`pilot=<option> assistant=<option>` (`cell_overrides`), validated like any single cell.
"""
from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import yaml
from hydra.errors import InstantiationException
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from vip.group_keys import GROUP_KEYS
from vip.policies.inference import ARCHITECTURES, PER_NETWORK, RUNTIMES, Inference
from vip.sim.coperf import ASSISTANT_EVALUATE
from vip.sim.engine import TrialParams
from vip.sim.physics import PhysicsParams
from vip.sim.trigger import FOLLOW, GateParams


class ConfigError(ValueError):
    """A configuration value is invalid; the message is one line naming the field."""


def _check(cond: bool, key: str, value: Any, expected: str) -> None:
    if not cond:
        raise ConfigError(f"{key}={value!r} is invalid: expected {expected}")


def _typed(cls, section: Mapping, prefix: str):
    """Build dataclass `cls` from a mapping, rejecting unknown keys and wrong types."""
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key in section:
        if key not in fields:
            raise ConfigError(f"{prefix}.{key} is not a known key: expected one of {', '.join(fields)}")
    kwargs = {}
    for name, f in fields.items():
        if name not in section:
            continue
        value = section[name]
        want = type(f.default) if f.default is not dataclasses.MISSING else None
        if want in (int, float) and not (isinstance(value, (int, float)) and not isinstance(value, bool)):
            raise ConfigError(f"{prefix}.{name}={value!r} is invalid: expected a number")
        if want is int and isinstance(value, float):
            _check(value.is_integer(), f"{prefix}.{name}", value, "a whole number")
            value = int(value)
        if want is float:
            value = float(value)
            _check(math.isfinite(value), f"{prefix}.{name}", value, "a finite number")
        kwargs[name] = value
    return cls(**kwargs)


def physics_params(section: Mapping) -> PhysicsParams:
    p = _typed(PhysicsParams, section, "physics")
    _check(p.k_gravity_rad_s2 >= 0, "physics.k_gravity_rad_s2", p.k_gravity_rad_s2, "a value ≥ 0 rad/s²")
    _check(p.k_spring_s2 >= 0, "physics.k_spring_s2", p.k_spring_s2, "a value ≥ 0")
    _check(p.k_damping_s >= 0, "physics.k_damping_s", p.k_damping_s, "a value ≥ 0")
    _check(p.joystick_gain_rad_s2 > 0, "physics.joystick_gain_rad_s2", p.joystick_gain_rad_s2, "a value > 0 rad/s²")
    _check(p.zero_input_drift_rad >= 0, "physics.zero_input_drift_rad", p.zero_input_drift_rad, "a value ≥ 0 rad")
    _check(p.accel_limit_rad_s2 >= 0, "physics.accel_limit_rad_s2", p.accel_limit_rad_s2, "a value ≥ 0 rad/s² (0: no limit)")
    _check(p.velocity_limit_rad_s >= 0, "physics.velocity_limit_rad_s", p.velocity_limit_rad_s, "a value ≥ 0 rad/s (0: no limit)")
    _check(0 < p.crash_angle_deg < 180, "physics.crash_angle_deg", p.crash_angle_deg, "a value in (0, 180) degrees")
    _check(0 <= p.reset_min_rad <= p.reset_max_rad < p.crash_angle_rad, "physics.reset_min_rad",
           p.reset_min_rad, "0 ≤ reset_min_rad ≤ reset_max_rad < the crash angle")
    _check(0 < p.dt_s <= 0.05, "physics.dt_s", p.dt_s, "a step in (0, 0.05] s")
    return p


CONF_DIR = str(Path(__file__).resolve().parent.parent / "conf")  # every entry point's Hydra config
PHYSICS_PRESET_DIR = Path(CONF_DIR) / "physics"


def physics_from(preset: "str | Mapping | PhysicsParams | None") -> PhysicsParams:
    """A preset name (conf/physics/<name>.yaml), a mapping of PhysicsParams fields, or params."""
    if preset is None:
        preset = "pyvip"
    if isinstance(preset, PhysicsParams):
        return preset
    if isinstance(preset, str):
        path = PHYSICS_PRESET_DIR / f"{preset}.yaml"
        if not path.exists():
            known = ", ".join(sorted(q.stem for q in PHYSICS_PRESET_DIR.glob("*.yaml")))
            raise ConfigError(f"physics: no preset {preset!r} (conf/physics/{preset}.yaml); expected one of {known}")
        preset = yaml.safe_load(path.read_text())
    return physics_params(dict(preset))


def trial_params(section: Mapping, prefix: str = "trial") -> TrialParams:
    t = _typed(TrialParams, section, prefix)
    _check(t.n_trials >= 1, f"{prefix}.n_trials", t.n_trials, "at least 1")
    _check(t.duration_s > 0, f"{prefix}.duration_s", t.duration_s, "a duration > 0 s")
    _check(t.seed >= 0, f"{prefix}.seed", t.seed, "a seed ≥ 0")
    _check(t.first_trial >= 0, f"{prefix}.first_trial", t.first_trial, "an index ≥ 0")
    _check(0 <= t.acceptance_prob <= 1, f"{prefix}.acceptance_prob", t.acceptance_prob, "a probability in [0, 1]")
    _check(t.reaction_delay_s >= 0, f"{prefix}.reaction_delay_s", t.reaction_delay_s, "a delay ≥ 0 s")
    _check(0 <= t.reaction_delay_jitter_s <= t.reaction_delay_s, f"{prefix}.reaction_delay_jitter_s",
           t.reaction_delay_jitter_s, "a jitter in [0, reaction_delay_s] s")
    _check(t.execution_noise >= 0, f"{prefix}.execution_noise", t.execution_noise, "a half-width ≥ 0")
    _check(t.follow in FOLLOW, f"{prefix}.follow", t.follow, f"one of {', '.join(FOLLOW)}")
    _check(t.ref_frame_rate_hz > 0, f"{prefix}.ref_frame_rate_hz", t.ref_frame_rate_hz, "a frame rate > 0 frames/s")
    _check(t.assistant_evaluate in ASSISTANT_EVALUATE, f"{prefix}.assistant_evaluate", t.assistant_evaluate,
           f"one of {', '.join(ASSISTANT_EVALUATE)}")
    _check(t.pilot_noise is None or isinstance(t.pilot_noise, bool), f"{prefix}.pilot_noise", t.pilot_noise,
           "null (on under follow=ref, off otherwise), true or false")
    return t


EXECUTE = ("human", *FOLLOW)  # the real-time loop's executed-action rules
FOLLOW_SETTINGS = ("acceptance_prob", "reaction_delay_s", "reaction_delay_jitter_s", "execution_noise",
                   "ref_frame_rate_hz", "pilot_noise")


def follow_params(execute: str, section: Mapping | None) -> TrialParams:
    """The real-time loop's rule (`execute`) and follow settings (`follow.*`; null or absent: the
    default of conf/trial/default.yaml) as TrialParams, checked exactly as `trial.*` is."""
    _check(execute in EXECUTE, "execute", execute, f"one of {', '.join(EXECUTE)}")
    section = dict(section or {})
    for key in section:
        if key not in FOLLOW_SETTINGS:
            raise ConfigError(f"follow.{key} is not a known key: expected one of {', '.join(FOLLOW_SETTINGS)}")
    given = {k: v for k, v in section.items() if v is not None}
    if execute != "human":
        given["follow"] = execute
    return trial_params(given, prefix="follow")


@dataclass(frozen=True)
class CrashPredictorSpec:
    gate: GateParams
    evaluate: str
    target: str | None
    kwargs: dict


def crash_predictor_spec(section: Mapping) -> CrashPredictorSpec:
    s = dict(section)
    target = s.pop("_target_", None)
    s.pop("name", None)
    gate = {k: s.pop(k) for k in ("safe_deg", "danger_deg", "threshold") if k in s}
    g = _typed(GateParams, gate, "crash_predictor")
    _check(0 <= g.threshold <= 1, "crash_predictor.threshold", g.threshold, "a probability in [0, 1]")
    _check(0 <= g.safe_deg <= g.danger_deg, "crash_predictor.safe_deg", g.safe_deg,
           "0 ≤ safe_deg ≤ danger_deg degrees")
    evaluate = s.pop("evaluate", "gated")
    _check(evaluate in ("gated", "always"), "crash_predictor.evaluate", evaluate, "'gated' or 'always'")
    return CrashPredictorSpec(g, evaluate, target, s)


INFERENCE_KEYS = ("runtime", "auto")
ONNX_PACKAGES = ("onnxruntime", "onnx")  # the session and the exporter (vip.policies.onnx_runtime)


def inference_settings(section: Mapping | None) -> Inference:
    """The `inference` section (conf/inference/default.yaml): how the networks of a cell, or of the pilot
    selection's solo flights, are evaluated."""
    _check(isinstance(section, Mapping), "inference", section, "a section with runtime and auto (conf/inference/default.yaml)")
    for key in section:
        if key not in INFERENCE_KEYS:
            raise ConfigError(f"inference.{key} is not a known key: expected one of {', '.join(INFERENCE_KEYS)}")
    runtime, auto = section.get("runtime"), section.get("auto")
    _check(runtime in RUNTIMES, "inference.runtime", runtime, f"one of {', '.join(RUNTIMES)}")
    _check(isinstance(auto, Mapping), "inference.auto", auto, f"a mapping of architecture → one of {', '.join(PER_NETWORK)}")
    for arch, choice in auto.items():
        if arch not in ARCHITECTURES:
            raise ConfigError(f"inference.auto.{arch} is not a known key: expected one of {', '.join(ARCHITECTURES)}")
        _check(choice in PER_NETWORK, f"inference.auto.{arch}", choice, f"one of {', '.join(PER_NETWORK)}")
    settings = Inference(runtime=runtime, auto=dict(auto))
    if settings.needs_onnx():
        missing = [m for m in ONNX_PACKAGES if importlib.util.find_spec(m) is None]
        _check(not missing, "inference.runtime", runtime,
               f"torch here: {' and '.join(missing)} not installed (install vip's dependencies: pip install -e .)")
    return settings


def resolve_target(path: str, key: str):
    """Import 'package.module.attr' for a `_target_`, with a one-line error."""
    module, _, attr = path.rpartition(".")
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError, ValueError) as e:
        raise ConfigError(f"{key}._target_={path!r} is invalid: cannot import it ({e})") from None


def build_policy(section: Mapping | None, role: str):
    """Instantiate a pilot/assistant/crash-predictor section with `hydra.utils.instantiate`, not
    recursively (a builder gets its keys as plain values and builds what it nests itself); an
    import or argument error is one line naming `role`.

    Returns None when the section has `_target_: null` (e.g. `assistant=none`)."""
    if section is None:
        return None
    s = dict(section)
    if s.get("_target_") is None:
        return None
    resolve_target(s["_target_"], role)  # Hydra's own message for a bad path is several lines
    try:
        return instantiate(s, _recursive_=False, _convert_="all")
    except InstantiationException as e:
        if isinstance(e.__cause__, TypeError):
            raise ConfigError(f"{role}: {e.__cause__}") from None
        if isinstance(e.__cause__, ValueError):
            raise _role_error(role, e.__cause__) from None
        if e.__cause__ is not None:  # the builder's own error (a model not registered, …), as it raised it
            raise e.__cause__ from None
        raise


def _role_error(role: str, e: ValueError) -> ConfigError:
    """A builder's "key=value is invalid: ..." as the config field `role.key=...`."""
    msg = str(e)
    return ConfigError(msg if msg.startswith(role) else f"{role}.{msg}")


def check_builder(section: Mapping, role: str) -> None:
    """Run the builder's own preflight, `check_<builder>(**keys)` in its module if there is one
    (e.g. `vip.policies.rl.check_external`: the zip exists and fits `algo`), so that what building
    would find out inside a run is one line before anything runs."""
    s = dict(section)
    target = s.pop("_target_", None)
    if target is None:
        return
    resolve_target(target, role)
    module, _, attr = target.rpartition(".")
    check = getattr(importlib.import_module(module), f"check_{attr}", None)
    if callable(check):
        try:
            check(**s)
        except ValueError as e:
            raise _role_error(role, e) from None


EXAMPLES = {"pilot": "pd,human_good", "assistant": "none,pd", "response": "lagged_0.4,ref_60"}


def _option_list(cfg: DictConfig | Mapping, key: str, group: str) -> list[str] | None:
    value = cfg.get(key) if isinstance(cfg, (DictConfig, Mapping)) else None
    if value is None:
        return None
    if OmegaConf.is_config(value):
        value = OmegaConf.to_container(value, resolve=True)
    _check(isinstance(value, (list, tuple)) and len(value) > 0, key, value,
           f"null or a non-empty list of {group} options, e.g. {key}=[{EXAMPLES[group]}]")
    for v in value:
        _check(isinstance(v, str) and v.strip() != "", key, value, f"a list of {group} option names")
    dup = sorted({v for v in value if value.count(v) > 1})
    _check(not dup, key, value, f"distinct options ({', '.join(dup)} listed twice)")
    return list(value)


def group_members(cfg: DictConfig | Mapping) -> dict[str, list[str]] | None:
    """The options a cell-group job lists, {"pilot": [...], "assistant": [...], "response": [...]}
    (only the groups whose list is set), or None when the job is one cell.

    `pilots` / `assistants` / `responses` must each be null or a non-empty list of distinct option
    names of the `pilot` / `assistant` / `response` group (whether each option exists is checked
    when its cell is composed). The group's cells are every listed pilot (or the job's pilot) ×
    every listed assistant (or the job's assistant) × every listed pilot-response rule (or the
    job's `response`)."""
    members = {g: names for g, key in GROUP_KEYS.items() if (names := _option_list(cfg, key, g)) is not None}
    return members or None


def _override_key(override: str) -> str:
    return override.split("=", 1)[0].lstrip("+~")


def cell_overrides(job_overrides: list[str], choices: Mapping[str, str]) -> list[str]:
    """The overrides that compose one cell of a group: the job's own, with each group in
    `choices` ({"pilot": "good_mars", "assistant": "sac"}) set to its option and both lists set
    to null — so each cell's config is exactly the config of `python -m vip.run <the same
    overrides> pilot=<option> assistant=<option>`."""
    drop = set(GROUP_KEYS.values()) | set(choices)
    keep = [o for o in job_overrides if _override_key(o) not in drop]
    return [*keep, *(f"{g}={name}" for g, name in choices.items()),
            *(f"{key}=null" for key in GROUP_KEYS.values())]


def group_choices(members: Mapping[str, list[str]]) -> list[dict[str, str]]:
    """Every cell of a group as its {group: option} choices, pilot-major."""
    groups = list(members)
    return [dict(zip(groups, combo)) for combo in itertools.product(*(members[g] for g in groups))]


def group_cells(job: DictConfig | Mapping, job_overrides: list[str]) -> list[tuple[str, list[str]]] | None:
    """The cells of a job for preflight (`vip.cli.preflight`): None for a single-cell job, else
    (label, overrides) per cell; the label names the list entries the cell comes from."""
    members = group_members(job)
    if members is None:
        return None
    return [(", ".join(f"{GROUP_KEYS[g]} entry {n!r}" for g, n in choice.items()),
             cell_overrides(job_overrides, choice)) for choice in group_choices(members)]


def to_container(cfg: DictConfig | Mapping) -> dict:
    """Resolved plain dict of a run config, without the `hydra` node."""
    if isinstance(cfg, DictConfig):
        return {k: OmegaConf.to_container(cfg[k], resolve=True) if OmegaConf.is_config(cfg[k]) else cfg[k]
                for k in cfg.keys() if k != "hydra"}
    return {k: v for k, v in cfg.items() if k != "hydra"}


def config_yaml(container: Mapping) -> str:
    """The YAML `OmegaConf.to_yaml` writes for a plain container (its dumper and options), without
    building a DictConfig of it first: that took ~20 ms of each cell's logging."""
    from omegaconf._utils import get_omega_conf_dumper

    return yaml.dump(dict(container), default_flow_style=False, allow_unicode=True, sort_keys=False,
                     Dumper=get_omega_conf_dumper())


@dataclass(frozen=True)
class RunConfig:
    """The validated parts of one cell's config (policies are built later, by role)."""

    physics: PhysicsParams
    trial: TrialParams
    crash_predictor: CrashPredictorSpec
    pilot: dict
    assistant: dict
    tracking: dict
    inference: Inference
    force: bool = False


def validate(cfg: DictConfig | Mapping) -> RunConfig:
    """Check every section of a composed run config; raise ConfigError on the first problem."""
    c = to_container(cfg)
    c.pop("hydra", None)
    for group in ("physics", "trial", "pilot", "assistant", "crash_predictor", "tracking"):
        _check(isinstance(c.get(group), dict), group, c.get(group), f"a '{group}' config group")
    for role in ("pilot", "assistant"):
        _check(isinstance(c[role].get("name"), str), f"{role}.name", c[role].get("name"), "a name")
    _check(c["pilot"].get("_target_") is not None, "pilot._target_", None, "a pilot (there is no 'none' pilot)")
    for role in ("pilot", "assistant"):
        check_builder(c[role], role)
    spec = crash_predictor_spec(c["crash_predictor"])
    if spec.target is not None:
        check_builder({"_target_": spec.target, **spec.kwargs}, "crash_predictor")
    return RunConfig(
        physics=physics_params(c["physics"]),
        trial=trial_params(c["trial"]),
        crash_predictor=spec,
        pilot=c["pilot"],
        assistant=c["assistant"],
        tracking=c["tracking"],
        inference=inference_settings(c.get("inference")),
        force=bool(c.get("force", False)),
    )
