"""Suite-wide options: the per-test timeout of slow and server tests, and `--fail-on-skip`.

Why `--fail-on-skip`: a test that skips itself when its service is missing (the PostgreSQL
tracking-server test) would otherwise leave a green run that tested nothing; CI passes it so a
skip fails the run. Why a longer timeout for `slow`/`server` tests: they train at real budgets or
start a database, and pytest-timeout's `timeout` (pyproject) is sized for the fast suite.
"""
from __future__ import annotations

import os
import shutil
import tempfile

import pytest

from vip.policies.onnx_cache import CACHE_ENV

LONG_MARKERS = ("slow", "server")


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
    # the suite's exported ONNX graphs in a folder of its own (the processes it starts inherit it),
    # not in the user's cache; a run that names one keeps it
    if not os.environ.get(CACHE_ENV):
        os.environ[CACHE_ENV] = config._vip_onnx_cache = tempfile.mkdtemp(prefix="vip-onnx-cache-")
    if config.getoption("--fail-on-skip"):
        config.pluginmanager.register(_FailOnSkip(), "vip-fail-on-skip")


def pytest_unconfigure(config):
    folder = getattr(config, "_vip_onnx_cache", None)
    if folder:  # the suite's own export cache goes with the run
        shutil.rmtree(folder, ignore_errors=True)
        os.environ.pop(CACHE_ENV, None)
