"""Suite-wide options: the per-test timeout of slow and server tests, `--fail-on-skip`, and
MLflow's process-wide store addresses put back after every test module.

Why `--fail-on-skip`: a test that skips itself when its service is missing (the PostgreSQL
tracking-server test) would otherwise leave a green run that tested nothing; CI passes it so a
skip fails the run. Why put the addresses back: `mlflow.set_tracking_uri` / `set_registry_uri`
(vip.tracking calls them) also set MLFLOW_TRACKING_URI / MLFLOW_REGISTRY_URI, which resetting the
URI to "" leaves behind, so a module's in-process tests would read the store of whichever module
the process ran before (`make test` spreads the modules over two processes, so that order is
not fixed). Per module, not per test: a module's tests run in their order, and some use the
store an earlier one set. Why a longer timeout for `slow`/`server` tests: they train at real budgets or
start a database, and pytest-timeout's `timeout` (pyproject) is sized for the fast suite.
Why the checkout check: the project's commands write their stores, data and run folders relative to
the folder they run in (`outputs/mlflow.db`, Hydra's `outputs/<command>/…`, MLflow's `./mlruns` for
a store made without an artifact root), so a test that runs one, or composes a cell, with the
checkout as its working folder writes into the user's own store; the run fails when a suite leaves
one of those behind where there was none (so a command run in this checkout during the suite can
trip it too).
"""
from __future__ import annotations

import os
import shutil
import sys
import tempfile
from pathlib import Path

import pytest

from vip.data.frame_cache import CACHE_ENV as FRAME_CACHE_ENV
from vip.policies.onnx_cache import CACHE_ENV

LONG_MARKERS = ("slow", "server")
ROOT = Path(__file__).resolve().parent.parent
# what the project's commands write into the folder they run in (see the module's docstring)
RUN_OUTPUTS = ("mlruns", "mlflow.db", "multirun", *(f"outputs/{p}" for p in (
    "mlflow.db", "mlartifacts", "data", "reports", "runs", "multirun", "train", "train-multirun", "generate",
    "select_pilots", "report-runs", "finetune", "finetune-multirun", "hitl_sim", "hitl_sim-runs", "human_ai", "play")))
MLFLOW_URI_ENV = ("MLFLOW_TRACKING_URI", "MLFLOW_REGISTRY_URI")


def _mlflow_addresses() -> tuple:
    """The environment's and (if mlflow is imported) mlflow's own tracking and registry URIs."""
    tracking_mod = sys.modules.get("mlflow.tracking._tracking_service.utils")
    registry_mod = sys.modules.get("mlflow.tracking._model_registry.utils")
    return ({k: os.environ.get(k) for k in MLFLOW_URI_ENV},
            getattr(tracking_mod, "_tracking_uri", None), getattr(registry_mod, "_registry_uri", None))


def _put_back(saved: tuple) -> None:
    env, tracking_uri, registry_uri = saved
    if "mlflow" in sys.modules:
        import mlflow

        mlflow.set_tracking_uri(tracking_uri)  # None unsets it (and its variable)
        mlflow.set_registry_uri(registry_uri)
    for k, v in env.items():  # the setters above write the variables: the saved values win
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v


@pytest.fixture(autouse=True, scope="module")
def _mlflow_addresses_per_module():
    saved = _mlflow_addresses()
    yield
    _put_back(saved)

def pytest_addoption(parser):
    parser.addoption("--fail-on-skip", action="store_true",
                     help="exit non-zero when any selected test is skipped (CI's server test)")
    parser.addini("slow_timeout", "per-test timeout in seconds of tests marked slow or server "
                  "(pytest-timeout's `timeout` applies to the others)")


def pytest_collection_modifyitems(config, items):
    seconds = config.getini("slow_timeout")
    if not seconds:
        return
    for item in items:
        if item.get_closest_marker("timeout") is None and any(item.get_closest_marker(m) for m in LONG_MARKERS):
            item.add_marker(pytest.mark.timeout(float(seconds)))


class _FailOnSkip:
    """Collects the skipped tests; a skip turns a passing run into a failing one."""

    def __init__(self):
        self.skipped: list[str] = []

    def pytest_runtest_logreport(self, report):
        if report.skipped and not hasattr(report, "wasxfail"):
            self.skipped.append(report.nodeid)

    def pytest_sessionfinish(self, session, exitstatus):
        if self.skipped and exitstatus == pytest.ExitCode.OK:
            session.exitstatus = pytest.ExitCode.TESTS_FAILED

    def pytest_terminal_summary(self, terminalreporter):
        if self.skipped:
            terminalreporter.write_line(f"--fail-on-skip: {len(self.skipped)} skipped, so the run fails: "
                                        + ", ".join(self.skipped), red=True)


def pytest_configure(config):
    # the suite's exported ONNX graphs and parsed data files in folders of its own (the processes it
    # starts inherit them), not in the user's caches; a run that names one keeps it
    config._vip_caches = []
    for env, prefix in ((CACHE_ENV, "vip-onnx-cache-"), (FRAME_CACHE_ENV, "vip-frame-cache-")):
        if not os.environ.get(env):
            os.environ[env] = folder = tempfile.mkdtemp(prefix=prefix)
            config._vip_caches.append((env, folder))
    if config.getoption("--fail-on-skip"):
        config.pluginmanager.register(_FailOnSkip(), "vip-fail-on-skip")
    if not hasattr(config, "workerinput"):  # the controller checks the checkout, once
        config.pluginmanager.register(_CheckoutUntouched(), "vip-checkout-untouched")


class _CheckoutUntouched:
    """Fails the run when the suite made one of RUN_OUTPUTS in the checkout where there was none."""

    def __init__(self):
        self.absent = [p for p in RUN_OUTPUTS if not (ROOT / p).exists()]
        self.made: list[str] = []

    def pytest_sessionfinish(self, session, exitstatus):
        self.made = [p for p in self.absent if (ROOT / p).exists()]
        if self.made and exitstatus == pytest.ExitCode.OK:
            session.exitstatus = pytest.ExitCode.TESTS_FAILED

    def pytest_terminal_summary(self, terminalreporter):
        if self.made:
            terminalreporter.write_line(f"the suite wrote into the checkout ({', '.join(self.made)}): a test ran a "
                                        "command or composed a cell with the checkout as its working folder", red=True)


def pytest_unconfigure(config):
    for env, folder in getattr(config, "_vip_caches", []):  # the suite's own caches go with the run
        shutil.rmtree(folder, ignore_errors=True)
        os.environ.pop(env, None)
