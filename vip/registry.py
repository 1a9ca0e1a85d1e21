"""Model registry: log trained models, find them by name and alias, load them for the engine.

Configs name models as `models:/<name>@<alias>`: trained models by their training profile's
alias (`@quick`, `@paper`, which each trainer moves to the version it registers), the digital
twins by their role's alias (`@good_mars`, set by vip.select_pilots), fine-tuned assistants by
`@hitl`. `models:/<name>/<version>` pins a version; a bare name still means the newest version.
A run whose model is missing fails at once with the command that trains it. Models are stored
without pickles (vip.models.store: architecture + weights, SB3 spec + state dicts, PD gains), and
a version whose files hold a pickle — every model logged before this format — is refused with
one line (`PickledModel`) before anything of it is loaded.
"""
from __future__ import annotations

import tempfile
from contextlib import contextmanager
import re
from functools import lru_cache
from pathlib import Path

import mlflow
import numpy as np
from mlflow.exceptions import MlflowException
from mlflow.tracking import MlflowClient

from vip.mlflow_names import Tag
from vip.models import store

TORCH_REQUIREMENTS = ["torch==2.13.0"]
SB3_REQUIREMENTS = ["stable-baselines3==2.2.1", "gymnasium==0.29.1", *TORCH_REQUIREMENTS]


class ModelNotRegistered(RuntimeError):
    """The named model (or alias) is not in the registry of the current tracking store."""


class PickledModel(ModelNotRegistered):
    """The version's files would run pickled code to load (or are not in vip's format). A kind
    of ModelNotRegistered: every entry point reports it the same way (one line, exit 2), and
    the remedy is the same — train the model again."""


class RegistryUnavailable(RuntimeError):
    """The registry could not be asked (server down, store broken): not the same as a missing model."""


# What a registry answers for a name, alias or version it does not hold.
NOT_FOUND = {"RESOURCE_DOES_NOT_EXIST", "INVALID_PARAMETER_VALUE", "NOT_FOUND"}


def parse(uri_or_name: str) -> tuple[str, str | None, str | None]:
    """'models:/name@alias' | 'models:/name/3' | 'name' → (name, alias, version)."""
    s = uri_or_name[len("models:/"):] if uri_or_name.startswith("models:/") else uri_or_name
    if "@" in s:
        name, alias = s.split("@", 1)
        return name, alias, None
    if "/" in s:
        name, version = s.rsplit("/", 1)
        return name, None, version
    return s, None, None


_resolved: list[dict] = []  # the innermost `resolving_once` scope's answers, (reference, registry) → version


@contextmanager
def resolving_once():
    """Within it, each reference is asked of the registry once and its answer reused. Why: a job
    preparing a cell group resolves the same few models several times per cell (resume key, run
    tags): 330 queries, ~2.5 s, for a grid job of 66 cells. A scope, not a process cache: an alias
    moved between two jobs (re-selected twins) is seen by the next one."""
    _resolved.append({})
    try:
        yield
    finally:
        _resolved.pop()


def resolve(uri_or_name: str, train_command: str | None = None):
    """The ModelVersion a name/alias/version refers to; ModelNotRegistered (one line) if absent,
    RegistryUnavailable (one line) if the registry did not answer."""
    if not _resolved:
        return _resolve(uri_or_name, train_command)
    key = (uri_or_name, mlflow.get_registry_uri())
    if key not in _resolved[-1]:
        _resolved[-1][key] = _resolve(uri_or_name, train_command)  # an error is raised, not kept
    return _resolved[-1][key]


def _resolve(uri_or_name: str, train_command: str | None):
    name, alias, version = parse(uri_or_name)
    client = MlflowClient()
    try:
        if alias:
            return client.get_model_version_by_alias(name, alias)
        if version:
            return client.get_model_version(name, version)
        versions = client.search_model_versions(f"name = '{name}'", order_by=["version_number DESC"],
                                                max_results=1)
        if versions:
            return versions[0]
    except MlflowException as e:
        if e.error_code not in NOT_FOUND:
            text = " ".join(str(e).split())
            errno = re.search(r"\[Errno -?\d+\] [^\"')(]+", text)  # e.g. "[Errno 111] Connection refused"
            reason = errno.group(0).strip() if errno else text[:200]
            raise RegistryUnavailable(f"the model registry {mlflow.get_registry_uri()} could not be asked for "
                                      f"'{uri_or_name}' ({reason}): expected a reachable MLflow store "
                                      "(tracking.uri / tracking.registry_uri)") from None
    hint = f"; train it with: {train_command}" if train_command else ""
    raise ModelNotRegistered(
        f"model '{uri_or_name}' is not registered in {mlflow.get_tracking_uri()}{hint}")


def solo_check(uri_or_name: str) -> str | None:
    """The solo check of the registered version a reference resolves to: "pass", "fail", or None
    for a version registered without one (a DL model, or an RL model trained before the check).
    Raises ModelNotRegistered like `resolve`. Why: a report should mark an assistant that
    cannot fly alone rather than rank it silently beside competent ones."""
    tags = getattr(resolve(uri_or_name), "tags", {}) or {}
    return tags.get(Tag.SOLO_CHECK)


def set_alias(name: str, alias: str, version: str | int) -> None:
    MlflowClient().set_registered_model_alias(name, alias, str(version))


def describe_version(name: str, version: str | int, tags: dict, description: str = "",
                     model_description: str | None = None) -> None:
    """Tag a new version and give it a description (and the registered model one), the same way
    for every trainer: the registry's pages then say what a version is without opening its run.
    Called before an alias moves to the version, so a reader never sees it bare."""
    client = MlflowClient()
    for key, value in tags.items():
        client.set_model_version_tag(name, str(version), key, str(value))
    if description:
        client.update_model_version(name, str(version), description=description)
    if model_description:
        client.update_registered_model(name, description=model_description)


def alias_run_versions(run_id: str, alias: str) -> list[str]:
    """Point `alias` at each version a training run registered where the alias is missing or
    on an older version (never back to an older one); returns the `name/version`s moved. Why:
    vip.train skips a model already trained with its config, and a version registered before
    the DL trainer set its profile's alias gets the alias this way (as a retrained one would)."""
    client = MlflowClient()
    moved = []
    for mv in client.search_model_versions(f"run_id = '{run_id}'"):
        try:
            current = client.get_model_version_by_alias(mv.name, alias)
        except MlflowException as e:
            if e.error_code not in NOT_FOUND:
                raise
            current = None
        if current is None or int(current.version) < int(mv.version):
            set_alias(mv.name, alias, mv.version)
            moved.append(f"{mv.name}/{mv.version}")
    return moved


def _log(files: Path, registered_name: str, example: np.ndarray, output: np.ndarray,
         pip_requirements: list[str], metadata: dict):
    """Log a model directory (vip.models.store) as a pyfunc whose loader is vip.models.store —
    no pickled python_model — with a signature and an input example, and register it."""
    from mlflow.models import infer_signature

    info = mlflow.pyfunc.log_model(name="model", loader_module="vip.models.store", data_path=str(files),
                                   signature=infer_signature(example, output), input_example=example,
                                   pip_requirements=pip_requirements, registered_model_name=registered_name,
                                   metadata={"vip_format": store.FORMAT, **metadata})
    return MlflowClient().get_model_version(registered_name, str(info.registered_model_version))


def log_torch(module, registered_name: str):
    """Log a network as architecture + weights (vip.models.store) and register it.

    Must be called inside an active run. Returns the new ModelVersion."""
    import torch

    was_training = module.training
    module.eval()
    example = store.network_example(module)
    with torch.no_grad():
        output = module(torch.from_numpy(example)).numpy().astype(np.float64)  # what predict returns
    module.train(was_training)
    with tempfile.TemporaryDirectory() as tmp:
        files = store.save_network(module, Path(tmp) / "network")
        return _log(files, registered_name, example, output, TORCH_REQUIREMENTS,
                    {"kind": "network", "class": type(module).__name__})


def log_sb3(model, m, profile: str, tags: dict[str, str] | None = None, description: str = "",
            model_description: str | None = None):
    """Log an SB3 assistant as its spec + state dicts (vip.models.store) and register it as
    `m["registered_name"]` (training kind `m["algo"]`) with alias `profile`; `tags` and the
    `description` go on the new version before the alias moves to it (a reader never sees it
    untagged). Inside an active run."""
    rng = np.random.default_rng(0)
    theta, omega = rng.uniform(-0.5, 0.5, 4), rng.uniform(-2.0, 2.0, 4)
    example = np.stack([np.cos(theta), np.sin(theta), omega], axis=1).astype(np.float32)  # [cos θ, sin θ, ω]
    output, _ = model.predict(example, deterministic=True)
    with tempfile.TemporaryDirectory() as tmp:
        files = store.save_sb3(model, Path(tmp) / "sb3", kind=m["algo"])
        spec = store.read_sb3_spec(files)
        mv = _log(files, m["registered_name"], example, np.asarray(output, np.float64)[:, 0], SB3_REQUIREMENTS,
                  {"kind": spec["kind"], "algo": spec["algo"]})
    describe_version(m["registered_name"], mv.version, tags or {}, description, model_description)
    set_alias(m["registered_name"], profile, mv.version)
    return MlflowClient().get_model_version(m["registered_name"], mv.version)


def log_pd(registered_name: str, kp: float, kd: float):
    """Log a PD assistant's gains (vip.models.store) and register them. Inside an active run."""
    example = np.array([[0.1, 0.0], [-0.2, 0.5]])  # [θ, ω] (rad, rad/s)
    with tempfile.TemporaryDirectory() as tmp:
        files = store.save_pd(kp, kd, Path(tmp) / "pd")
        return _log(files, registered_name, example, store.pd_action({"kp": kp, "kd": kd}, example), ["numpy"],
                    {"kind": "pd"})


def _refusal(local: Path) -> str | None:
    """Why a downloaded version must not be loaded (None: it may)."""
    parts = store.pickled_parts(local)
    if parts:
        more = f", +{len(parts) - 3} more" if len(parts) > 3 else ""
        return f"holds pickled code ({', '.join(parts[:3])}{more})"
    if store.spec_file(local) is None:
        return f"is not in vip's model format (no {', '.join(store.SPECS)})"
    return None


class _Refused(Exception):
    """A reason to refuse a version; `load` words it with the version and the train command."""


def _refused(mv, reason: str, train_command: str | None) -> PickledModel:
    return PickledModel(f"models:/{mv.name}/{mv.version} {reason}; retrain with `make models`"
                        + (f" (or `{train_command}`)" if train_command else ""))


@contextmanager
def _download(name: str, version: str):
    with tempfile.TemporaryDirectory() as tmp:
        yield Path(mlflow.artifacts.download_artifacts(artifact_uri=f"models:/{name}/{version}", dst_path=tmp))


@contextmanager
def model_files(uri_or_name: str, train_command: str | None = None):
    """(ModelVersion, local directory) of a registered model's files, checked to hold nothing
    pickled (else PickledModel); the directory is deleted on exit."""
    mv = resolve(uri_or_name, train_command)
    with _download(mv.name, str(mv.version)) as local:
        reason = _refusal(local)
        if reason:
            raise _refused(mv, reason, train_command)
        yield mv, local


@lru_cache(maxsize=128)
def _load_version(name: str, version: str, registry_uri: str):
    with _download(name, version) as local:
        reason = _refusal(local)
        if reason:
            raise _Refused(reason)
        try:
            return store.load(local)[1]
        except store.ModelFormatError as e:
            raise _Refused(f"cannot be rebuilt ({e})") from None


def load(uri_or_name: str, train_command: str | None = None):
    """A registered model rebuilt from its files (cached per process and version): a network in
    eval mode, an SB3 policy, or a PD assistant's gains. Missing → ModelNotRegistered; pickled
    or not rebuildable → PickledModel; both one line naming `train_command`."""
    mv = resolve(uri_or_name, train_command)
    try:
        return _load_version(mv.name, str(mv.version), mlflow.get_registry_uri())
    except _Refused as e:
        raise _refused(mv, str(e), train_command) from None


def load_torch(uri_or_name: str, train_command: str | None = None):
    """A registered network in eval mode (see `load`)."""
    import torch

    module = load(uri_or_name, train_command)
    if not isinstance(module, torch.nn.Module):
        raise ValueError(f"model '{uri_or_name}' is not a network but a {type(module).__name__}")
    return module


@lru_cache(maxsize=256)
def _refusal_of(name: str, version: str, registry_uri: str) -> str | None:
    with _download(name, version) as local:
        return _refusal(local)


def check(uri_or_name: str, train_command: str | None = None) -> None:
    """Before anything runs: ModelNotRegistered if missing, PickledModel if its files hold a
    pickle (read, never unpickled; the model itself is not built here)."""
    mv = resolve(uri_or_name, train_command)
    reason = _refusal_of(mv.name, str(mv.version), mlflow.get_registry_uri())
    if reason:
        raise _refused(mv, reason, train_command)


def resolved_version(uri_or_name: str) -> str:
    """What a model reference stands for right now: `name/version`, plus the network and the
    sampling spread a twin role version points at. Part of a cell's resume key, so that a moved
    alias or a newer version (re-selected twins, retrained assistants) reruns the cell instead of
    reusing numbers of another model."""
    mv = resolve(uri_or_name)
    out = f"{mv.name}/{mv.version}"
    tags = getattr(mv, "tags", {}) or {}
    if tags.get("network"):
        out += f" -> {tags['network']}"
    if tags.get("spread"):
        out += f" spread {tags['spread']}"
    return out


def resolved_models(sections: dict) -> dict[str, str]:
    """{role: resolved_version} for every config section naming a registered `model`."""
    return {role: resolved_version(s["model"]) for role, s in sections.items()
            if isinstance(s, dict) and isinstance(s.get("model"), str) and s["model"].startswith("models:/")}
