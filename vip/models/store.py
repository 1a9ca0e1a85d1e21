"""Pickle-free model files: what a registered model's artifacts hold and how they are rebuilt.

Why: a pickled torch module or a cloudpickled pyfunc runs, when it is loaded, code written by
whoever logged it — on a shared tracking server (`tracking=server`) anyone who can log a run —
and it loads only where the pickled classes still import as they were. Here a model is data:

* networks (DL twins and assistants, the crash predictor) — `architecture.json`: the class, one
  of `NETWORKS`, and its constructor's keyword arguments (`module.architecture()`), plus
  `weights.pt`: the state dict, normalisation statistics included (they are buffers). Rebuilt by
  calling the class and `torch.load(..., weights_only=True)`.
* SB3 assistants — `sb3.json`: algorithm, policy alias and kwargs, observation and action spaces,
  the constructor's hyper-parameters and action noise; plus one `<name>.pth` state dict per SB3
  parameter group (policy, optimisers) and `pytorch_variables.pth` (SAC's entropy coefficient).
  SB3's own zip is not used: its `data` entry holds cloudpickled spaces and schedules.
* PD assistants — `pd.json`: the two gains.

A model directory is logged as an MLflow pyfunc whose loader is this module (`_load_pyfunc`), so
`mlflow.pyfunc.load_model(uri).predict(x)` works wherever vip is installed, and nothing in the
store is unpickled. `pickled_parts` names what in a downloaded model is pickled; the registry
refuses such versions (vip.registry.PickledModel).
"""
from __future__ import annotations

import importlib
import io
import json
import zipfile
from pathlib import Path

import numpy as np

from vip.sim.policy import window_samples

FORMAT = 1
ARCHITECTURE = "architecture.json"
WEIGHTS = "weights.pt"
SB3_SPEC = "sb3.json"
SB3_VARIABLES = "pytorch_variables"
PD_SPEC = "pd.json"
SPECS = (ARCHITECTURE, SB3_SPEC, PD_SPEC)
# The only classes a stored network may name: it is rebuilt by calling one of them.
NETWORKS = ("vip.models.mlp.MLPRegressor", "vip.models.recurrent.RecurrentRegressor",
            "vip.models.crash_gru.CrashGRU")
SB3_CLASSES = {"sac": "SAC", "ddpg": "DDPG", "td3": "TD3", "ppo": "PPO", "a2c": "A2C"}
# Constructor arguments of an SB3 algorithm that are not hyper-parameters (or are stored apart).
_SB3_NOT_STORED = {"self", "policy", "env", "policy_kwargs", "action_noise", "replay_buffer_class",
                   "tensorboard_log", "verbose", "seed", "device", "_init_setup_model", "stats_window_size"}
PICKLE_SUFFIXES = (".pkl", ".pickle", ".cloudpickle", ".joblib")
TORCH_SUFFIXES = (".pt", ".pth", ".bin", ".ckpt")
# MLmodel flavour keys that mean "this flavour unpickles something when loaded".
PICKLE_KEYS = ("python_model", "cloudpickle_version", "pickle_module_name")


class ModelFormatError(ValueError):
    """A model directory (or SB3 zip) that cannot be rebuilt without unpickling, in one line."""


def _jsonable(x, where: str):
    """Plain JSON data (numpy scalars and tuples converted) or ModelFormatError naming `where`."""
    if isinstance(x, (bool, str)) or x is None:
        return x
    if isinstance(x, (int, float, np.integer, np.floating)):
        return x.item() if isinstance(x, np.generic) else x
    if isinstance(x, (list, tuple)):
        return [_jsonable(v, f"{where}[{i}]") for i, v in enumerate(x)]
    if isinstance(x, dict):
        return {str(k): _jsonable(v, f"{where}.{k}") for k, v in x.items()}
    raise ModelFormatError(f"{where}={x!r} cannot be stored without pickling it")


def _write_json(path: Path, data: dict) -> None:
    path.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")


def _read_spec(path: Path) -> dict:
    spec = json.loads(path.read_text())
    if not isinstance(spec, dict):
        raise ModelFormatError(f"{path.name} is not a JSON object")
    if int(spec.get("format", 0)) > FORMAT:  # written by a newer vip: its meaning may have changed
        raise ModelFormatError(f"{path.name} is in format {spec['format']!r}; this vip reads format {FORMAT}")
    return spec


def _torch_load(path_or_bytes, what: str):
    """torch.load restricted to tensors and plain containers; anything else is a ModelFormatError."""
    import torch

    src = io.BytesIO(path_or_bytes) if isinstance(path_or_bytes, bytes) else path_or_bytes
    try:
        return torch.load(src, map_location="cpu", weights_only=True)
    except Exception as e:  # UnpicklingError for pickled objects, others for broken files
        raise ModelFormatError(f"{what} does not load as plain weights ({type(e).__name__})") from e


# What torch.save writes for state dicts of float tensors (every weights file vip writes, SB3's
# policy and optimiser states): a subset of the globals torch's weights-only unpickler allows.
PLAIN_GLOBALS = frozenset({"collections OrderedDict", "torch._utils _rebuild_tensor_v2", "torch FloatStorage"})
# opcodes that name or call a global other than through GLOBAL (whose argument the scan reads)
_OTHER_GLOBALS = frozenset({"STACK_GLOBAL", "INST", "EXT1", "EXT2", "EXT4"})


def _names_only_plain_globals(path: Path) -> bool:
    """True when the torch file's pickle names no global outside PLAIN_GLOBALS — then no
    unpickler can call anything but those, so it holds no pickled objects — read with pickletools,
    without importing torch (~2 s: the preflight's model check runs in the command's own process,
    which never needs torch). False: not known this way; torch decides."""
    import pickletools

    try:
        with zipfile.ZipFile(path) as z:
            pickles = [n for n in z.namelist() if n.endswith("/data.pkl") or n == "data.pkl"]
            if len(pickles) != 1:
                return False
            for op, arg, _ in pickletools.genops(z.read(pickles[0])):
                if op.name in _OTHER_GLOBALS or (op.name == "GLOBAL" and arg not in PLAIN_GLOBALS):
                    return False
    except Exception:  # not a zip, a broken pickle: torch decides (and names the problem)
        return False
    return True


def _is_pickle_of_objects(path: Path) -> bool:
    """A torch file that only a full unpickler reads (a module, any object but tensors)."""
    import pickle

    if _names_only_plain_globals(path):
        return False
    try:
        _torch_load(path, path.name)
    except ModelFormatError as e:
        return isinstance(e.__cause__, pickle.UnpicklingError)
    return False


# ---------------------------------------------------------------------------------------------
# Networks

def _network_class(qualname: str):
    if qualname not in NETWORKS:
        raise ModelFormatError(f"{ARCHITECTURE} names class {qualname!r}, not one of vip's networks "
                               f"({', '.join(NETWORKS)})")
    module, _, name = qualname.rpartition(".")
    return getattr(importlib.import_module(module), name)


def save_network(module, path: str | Path) -> Path:
    """Write `module` as architecture.json + weights.pt into the directory `path`."""
    import torch

    qualname = f"{type(module).__module__}.{type(module).__qualname__}"
    _network_class(qualname)
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    _write_json(path / ARCHITECTURE, {"format": FORMAT, "class": qualname,
                                      "kwargs": _jsonable(module.architecture(), "architecture")})
    torch.save({k: v.detach().cpu().clone() for k, v in module.state_dict().items()}, path / WEIGHTS)
    return path


def load_network(path: str | Path):
    """Rebuild a network written by `save_network` (in eval mode, on the CPU)."""
    path = Path(path)
    spec = _read_spec(path / ARCHITECTURE)
    cls = _network_class(str(spec.get("class")))
    try:
        module = cls(**spec.get("kwargs", {}))
    except (TypeError, ValueError) as e:
        raise ModelFormatError(f"{ARCHITECTURE} does not build {spec['class']}: {e}") from None
    try:
        module.load_state_dict(_torch_load(path / WEIGHTS, WEIGHTS))
    except RuntimeError as e:
        raise ModelFormatError(f"{WEIGHTS} does not fit {spec['class']}: {str(e).splitlines()[0]}") from None
    return module.eval()


def network_example(module) -> np.ndarray:
    """A small input batch of the network's shape (B, W, F), for the logged signature."""
    # lazy: torch (~2 s); vip.registry imports this module, and vip.run --help imports vip.registry
    from vip.models import crash_gru, dl_common

    if isinstance(module, crash_gru.CrashGRU):  # its window does not include the current sample
        shape = (window_samples(module.window_s, module.sample_rate_hz, include_current=False), crash_gru.N_FEATURES)
    else:
        shape = (module.n_steps, dl_common.N_FEATURES)
    return np.random.default_rng(0).normal(0.0, 0.1, (2, *shape)).astype(np.float32)


# ---------------------------------------------------------------------------------------------
# Stable-baselines3 assistants

def sb3_class(algo: str):
    """The stable-baselines3 algorithm class for 'sac' | 'ddpg' | 'td3' | 'ppo' | 'a2c'."""
    import stable_baselines3

    key = str(algo).lower()
    if key not in SB3_CLASSES:
        raise ValueError(f"algo={algo!r} is invalid: expected one of {', '.join(SB3_CLASSES)}")
    return getattr(stable_baselines3, SB3_CLASSES[key])


def _box_spec(space, what: str) -> dict:
    from gymnasium import spaces

    if not isinstance(space, spaces.Box):
        raise ModelFormatError(f"{what} {space!r} is not a Box: only Box spaces are stored")
    return {"low": space.low.tolist(), "high": space.high.tolist(), "shape": list(space.shape),
            "dtype": str(space.dtype)}


def _box(spec: dict):
    from gymnasium import spaces

    dtype = np.dtype(spec["dtype"])
    shape = tuple(spec["shape"])
    return spaces.Box(np.asarray(spec["low"], dtype).reshape(shape), np.asarray(spec["high"], dtype).reshape(shape),
                      shape=shape, dtype=dtype)


def _policy_alias(model) -> str:
    for alias, cls in type(model).policy_aliases.items():
        if type(model.policy) is cls:
            return alias
    raise ModelFormatError(f"policy class {type(model.policy).__name__} has no alias of {type(model).__name__}")


def _hyperparams(model) -> dict:
    """The algorithm's constructor arguments as the model holds them (plain values only)."""
    import inspect

    out = {}
    for name in inspect.signature(type(model).__init__).parameters:
        if name in _SB3_NOT_STORED or not hasattr(model, name):
            continue
        value = getattr(model, name)
        if name == "train_freq" and hasattr(value, "unit"):
            value = [int(value.frequency), value.unit.value]
        if callable(value):  # a schedule: not needed to act; fine-tuning sets its own rate
            continue
        out[name] = _jsonable(value, f"hyperparams.{name}")
    return out


def _noise_spec(noise) -> dict | None:
    from stable_baselines3.common.noise import NormalActionNoise, VectorizedActionNoise

    if noise is None:
        return None
    if isinstance(noise, VectorizedActionNoise):  # SB3's per-env copies; `learn` wraps it again
        noise = noise.base_noise
    if type(noise) is not NormalActionNoise:
        raise ModelFormatError(f"action noise {type(noise).__name__} cannot be stored (NormalActionNoise only)")
    return {"class": "NormalActionNoise", "mean": noise._mu.tolist(), "sigma": noise._sigma.tolist()}


def save_sb3(model, path: str | Path, kind: str) -> Path:
    """Write an SB3 algorithm as sb3.json + state-dict files into the directory `path`."""
    import torch

    algo = next((k for k, v in SB3_CLASSES.items() if type(model).__name__ == v), None)
    if algo is None:
        raise ModelFormatError(f"{type(model).__name__} is not one of {', '.join(SB3_CLASSES.values())}")
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    state_names, variable_names = model._get_torch_save_params()
    params = model.get_parameters()
    for name in state_names:
        torch.save(params[name], path / f"{name}.pth")
    variables = {}
    for name in variable_names:
        obj = model
        for part in name.split("."):
            obj = getattr(obj, part)
        variables[name] = obj.detach().cpu().clone()
    torch.save(variables, path / f"{SB3_VARIABLES}.pth")
    _write_json(path / SB3_SPEC, {
        "format": FORMAT, "algo": algo, "kind": str(kind), "policy": _policy_alias(model),
        "policy_kwargs": _jsonable(model.policy_kwargs, "policy_kwargs"),
        "observation_space": _box_spec(model.observation_space, "observation space"),
        "action_space": _box_spec(model.action_space, "action space"),
        "hyperparams": _hyperparams(model), "action_noise": _noise_spec(model.action_noise),
        "state_dicts": list(state_names), "variables": list(variable_names),
        "sb3_version": importlib.import_module("stable_baselines3").__version__,
    })
    return path


def read_sb3_spec(path: str | Path) -> dict:
    return _read_spec(Path(path) / SB3_SPEC)


def _policy(algo: str, alias: str, observation_space, action_space, policy_kwargs: dict, state_dict):
    """An SB3 policy built from its class and kwargs, with `state_dict` loaded (eval mode, CPU)."""
    cls = sb3_class(algo).policy_aliases.get(alias)
    if cls is None:
        raise ModelFormatError(f"policy {alias!r} is not a policy of {algo}")
    policy = cls(observation_space, action_space, lambda _: 0.0, **policy_kwargs)
    try:
        policy.load_state_dict(state_dict)
    except RuntimeError as e:
        raise ModelFormatError(f"the policy weights do not fit {algo} {alias} {policy_kwargs}: "
                               f"{str(e).splitlines()[0]}") from None
    policy.set_training_mode(False)
    return policy.to("cpu")


def load_sb3_policy(path: str | Path):
    """The SB3 policy of a directory written by `save_sb3` (enough to act; no optimiser)."""
    path = Path(path)
    s = read_sb3_spec(path)
    return _policy(s["algo"], s["policy"], _box(s["observation_space"]), _box(s["action_space"]),
                   s["policy_kwargs"], _torch_load(path / "policy.pth", "policy.pth"))


def load_sb3_algorithm(path: str | Path, env=None, learning_rate: float = 0.0):
    """The full SB3 algorithm of a `save_sb3` directory, to train further: built from its
    hyper-parameters (the learning rate replaced by `learning_rate`), every state dict and
    variable put back. Without `env` it can act and be trained offline, not collect experience."""
    import torch
    from stable_baselines3.common.noise import NormalActionNoise

    path = Path(path)
    s = read_sb3_spec(path)
    hp = dict(s["hyperparams"])
    hp["learning_rate"] = float(learning_rate)
    if isinstance(hp.get("train_freq"), list):
        hp["train_freq"] = tuple(hp["train_freq"])
    noise = s.get("action_noise")
    if noise:
        noise = NormalActionNoise(mean=np.asarray(noise["mean"]), sigma=np.asarray(noise["sigma"]))
    model = sb3_class(s["algo"])(s["policy"], env, device="cpu", policy_kwargs=dict(s["policy_kwargs"]),
                                 action_noise=noise, _init_setup_model=False, **hp)
    obs_space, act_space = _box(s["observation_space"]), _box(s["action_space"])
    if env is None:
        model.observation_space, model.action_space, model.n_envs = obs_space, act_space, 1
    elif model.observation_space != obs_space or model.action_space != act_space:
        raise ModelFormatError(f"the env's spaces {model.observation_space}, {model.action_space} differ from "
                               f"the model's {obs_space}, {act_space}")
    model._setup_model()
    model.set_parameters({n: _torch_load(path / f"{n}.pth", f"{n}.pth") for n in s["state_dicts"]},
                         exact_match=True, device="cpu")
    variables = _torch_load(path / f"{SB3_VARIABLES}.pth", f"{SB3_VARIABLES}.pth")
    for name in s["variables"]:
        obj = model
        for part in name.split("."):
            obj = getattr(obj, part)
        with torch.no_grad():
            obj.copy_(variables[name])
    model.policy.set_training_mode(False)
    return model


# SB3 zips (external assistants): `data` is JSON whose non-JSON values are cloudpickled; only its
# plain values and the readable attributes SB3 writes next to each pickled one are read here.

_ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "SiLU", "GELU", "Sigmoid", "Softplus")


def _readable(entry):
    """A `data` value without unpickling: plain JSON as is; a pickled one by its readable items."""
    if not (isinstance(entry, dict) and ":serialized:" in entry):
        return entry
    return {k: v for k, v in entry.items() if k not in (":type:", ":serialized:")}


def _zip_policy_kwargs(data: dict, algo: str) -> dict:
    import torch

    kwargs = dict(_readable(data.get("policy_kwargs") or {}))
    if isinstance(kwargs.get("optimizer_class"), str):  # a pickled class; acting needs no optimiser
        kwargs.pop("optimizer_class")
    fn = kwargs.get("activation_fn")
    if isinstance(fn, str):  # written by SB3 as "<class 'torch.nn.modules.activation.ReLU'>"
        name = fn.rstrip("'>").rpartition(".")[2]
        if name not in _ACTIVATIONS:
            raise ModelFormatError(f"policy_kwargs.activation_fn={fn} is not one of {', '.join(_ACTIVATIONS)}")
        kwargs["activation_fn"] = getattr(torch.nn, name)
    for key, value in kwargs.items():
        if isinstance(value, str) and value.startswith("<"):
            raise ModelFormatError(f"policy_kwargs.{key}={value} cannot be rebuilt without unpickling")
    if algo == "sac" and "use_sde" in data and "use_sde" not in kwargs:  # the policy's use_sde is the algorithm's
        kwargs["use_sde"] = bool(data["use_sde"])
    return kwargs


def _zip_box(entry, what: str):
    """A Box space from the readable attributes SB3 writes next to its pickle."""
    from gymnasium import spaces

    attrs = _readable(entry) or {}
    try:
        shape = tuple(int(n) for n in attrs.get("_shape") or attrs["shape"])
        dtype = np.dtype(str(attrs.get("dtype", "float32")))

        def bound(key):
            text = str(attrs[key]).replace("[", " ").replace("]", " ").split()
            values = np.asarray([float(v) for v in text], dtype)
            return np.broadcast_to(values, shape).copy() if values.size in (1, int(np.prod(shape))) else None

        low, high = bound("low"), bound("high")
    except (KeyError, TypeError, ValueError):
        low = high = None
    if low is None or high is None:
        raise ModelFormatError(f"the zip's {what} cannot be read without unpickling")
    return spaces.Box(low.reshape(shape), high.reshape(shape), shape=shape, dtype=dtype)


def sb3_policy_from_zip(path: str | Path, algo: str):
    """The policy of an SB3 zip (`model.save`) with the weights of its `policy.pth`, the rest
    read from the plain parts of its `data`: nothing in the zip is unpickled."""
    path = Path(path)
    if not path.exists():
        raise ValueError(f"path={str(path)!r} is invalid: no such SB3 zip")
    try:
        with zipfile.ZipFile(path) as z:
            data = json.loads(z.read("data").decode())
            weights = z.read("policy.pth")
    except (zipfile.BadZipFile, KeyError, ValueError) as e:
        raise ModelFormatError(f"{path} is not an SB3 zip with data and policy.pth ({e})") from None
    return _policy(algo, "MlpPolicy", _zip_box(data.get("observation_space"), "observation space"),
                   _zip_box(data.get("action_space"), "action space"), _zip_policy_kwargs(data, algo),
                   _torch_load(weights, f"{path.name}/policy.pth"))


# ---------------------------------------------------------------------------------------------
# PD assistants

def save_pd(kp: float, kd: float, path: str | Path) -> Path:
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    _write_json(path / PD_SPEC, {"format": FORMAT, "kp": float(kp), "kd": float(kd)})
    return path


def pd_action(gains: dict, obs: np.ndarray) -> np.ndarray:
    """[θ, ω] (N, 2) → d (N,) of a PD assistant with these gains."""
    x = np.asarray(obs, float).reshape(-1, 2)
    return np.clip(-(gains["kp"] * x[:, 0] + gains["kd"] * x[:, 1]), -1.0, 1.0)


# ---------------------------------------------------------------------------------------------
# Checks and MLflow's loader

def pickled_parts(path: str | Path) -> list[str]:
    """What in a downloaded model directory would be unpickled to load it (empty: nothing):
    pickle files, MLmodel flavours that unpickle (cloudpickled python_model, pickled torch
    modules), torch files that are not plain weights, SB3 zips with cloudpickled data."""
    import yaml

    root = Path(path)
    found = []
    for f in sorted(p for p in root.rglob("*") if p.is_file()):
        rel = f.relative_to(root).as_posix()
        suffix = f.suffix.lower()
        if suffix in PICKLE_SUFFIXES:
            found.append(rel)
        elif f.name == "MLmodel":
            flavors = (yaml.safe_load(f.read_text()) or {}).get("flavors") or {}
            found += [f"MLmodel {name}.{key}" for name, fl in flavors.items() for key in PICKLE_KEYS
                      if isinstance(fl, dict) and fl.get(key)]
            found += [f"MLmodel {name}.serialization_format" for name, fl in flavors.items()
                      if isinstance(fl, dict) and fl.get("serialization_format") == "pickle"]
        elif suffix in TORCH_SUFFIXES and _is_pickle_of_objects(f):
            found.append(rel)
        elif suffix == ".zip" and zipfile.is_zipfile(f):
            with zipfile.ZipFile(f) as z:
                names = z.namelist()
                if any(n.lower().endswith(PICKLE_SUFFIXES) for n in names) or (
                        "data" in names and b":serialized:" in z.read("data")):
                    found.append(rel)
    return found


def spec_file(path: str | Path) -> Path | None:
    """The spec (architecture.json, sb3.json or pd.json) under a model directory, if any."""
    hits = [p for name in SPECS for p in sorted(Path(path).rglob(name))]
    return hits[0] if hits else None


def load(path: str | Path) -> tuple[str, object]:
    """(spec file name, what it describes) of a model directory: a network (nn.Module), an SB3
    policy, or PD gains (dict).

    Rebuilding leaves torch's random generator where it was: a module's constructor draws the
    initial weights the saved ones then replace, and a model the process has loaded before comes
    from a cache and draws nothing, so code that seeds torch and then loads (a VIP twin's warm
    start) would otherwise get other numbers depending on what the process loaded earlier."""
    spec = spec_file(path)
    if spec is None:
        raise ModelFormatError(f"no {', '.join(SPECS)} in the model's files")
    if spec.name not in (ARCHITECTURE, SB3_SPEC):
        return spec.name, _read_spec(spec)
    import torch  # lazy, as in network_example

    with torch.random.fork_rng(devices=[]):
        return spec.name, (load_network if spec.name == ARCHITECTURE else load_sb3_policy)(spec.parent)


class _Predictor:
    """pyfunc model: a network takes its input windows (B, W, F), an SB3 policy observations
    (N, 3), a PD assistant [θ, ω] (N, 2); each returns one value per row (float64)."""

    def __init__(self, spec: str, obj):
        self.spec, self.obj = spec, obj

    def predict(self, model_input, params=None):
        import torch

        x = np.ascontiguousarray(model_input, dtype=np.float32)
        if self.spec == PD_SPEC:
            return pd_action(self.obj, x)
        if self.spec == ARCHITECTURE:
            with torch.inference_mode():
                return self.obj(torch.from_numpy(x)).numpy().astype(np.float64)
        actions, _ = self.obj.predict(x.reshape(len(x), -1), deterministic=True)
        return np.asarray(actions).reshape(len(x), -1)[:, 0].astype(np.float64)


def _load_pyfunc(data_path: str):
    """MLflow's entry (`python_function.loader_module`): the model's data directory → predictor."""
    return _Predictor(*load(data_path))
