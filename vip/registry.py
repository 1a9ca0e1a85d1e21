"""Model registry: log trained models, find them by name and alias, load them for the engine.

Configs name models as `models:/<name>@<alias>` (or a bare registered name: newest version).
A run whose model is missing fails at once with the command that trains it.
"""
from __future__ import annotations

import re
from functools import lru_cache

import mlflow
from mlflow.exceptions import MlflowException
from mlflow.tracking import MlflowClient

TORCH_REQUIREMENTS = ["torch==2.13.0"]
SOLO_CHECK_TAG = "vip.solo_check"  # on RL training runs and their registered versions: pass | fail


class ModelNotRegistered(RuntimeError):
    """The named model (or alias) is not in the registry of the current tracking store."""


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


def resolve(uri_or_name: str, train_command: str | None = None):
    """The ModelVersion a name/alias/version refers to; ModelNotRegistered (one line) if absent,
    RegistryUnavailable (one line) if the registry did not answer."""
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
    return tags.get(SOLO_CHECK_TAG)


def set_alias(name: str, alias: str, version: str | int) -> None:
    MlflowClient().set_registered_model_alias(name, alias, str(version))


def log_torch(module, registered_name: str, artifact_name: str = "model"):
    """Log a torch module (pickled, so it loads back as the same class) and register it.

    Must be called inside an active run. Returns the new ModelVersion."""
    info = mlflow.pytorch.log_model(module, name=artifact_name, serialization_format="pickle",
                                    pip_requirements=TORCH_REQUIREMENTS,
                                    registered_model_name=registered_name)
    return MlflowClient().get_model_version(registered_name, str(info.registered_model_version))


@lru_cache(maxsize=64)
def _load_torch_version(name: str, version: str, registry_uri: str):
    module = mlflow.pytorch.load_model(f"models:/{name}/{version}", map_location="cpu")
    module.eval()
    return module


def load_torch(uri_or_name: str, train_command: str | None = None):
    """Load a registered torch module in eval mode (cached per process and version)."""
    mv = resolve(uri_or_name, train_command)
    return _load_torch_version(mv.name, str(mv.version), mlflow.get_registry_uri())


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
