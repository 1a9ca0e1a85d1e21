"""The suite's own options (tests/conftest.py), run on small generated test files."""
from __future__ import annotations

from pathlib import Path

import pytest

pytest_plugins = ["pytester"]

CONFTEST = (Path(__file__).parent / "conftest.py").read_text()
INI = """
[pytest]
markers =
    slow: long
    server: needs a server
timeout = 300
slow_timeout = 1800
"""


@pytest.fixture
def suite(pytester):
    pytester.makeconftest(CONFTEST)
    pytester.makeini(INI)
    pytester.makepyfile(test_some="""
        import pytest

        def test_runs():
            pass

        def test_skips():
            pytest.skip("no database here")

        @pytest.mark.xfail(reason="known", strict=True)
        def test_expected_failure():
            assert False
    """)
    return pytester


def test_a_skip_fails_the_run_only_with_fail_on_skip(suite):
    plain = suite.runpytest()
    plain.assert_outcomes(passed=1, skipped=1, xfailed=1)
    assert plain.ret == 0
    strict = suite.runpytest("--fail-on-skip", "-rs")
    strict.assert_outcomes(passed=1, skipped=1, xfailed=1)
    assert strict.ret == pytest.ExitCode.TESTS_FAILED
    strict.stdout.fnmatch_lines(["*--fail-on-skip: 1 skipped, so the run fails*test_skips*", "*no database here*"])


def test_without_skips_fail_on_skip_changes_nothing(suite):
    r = suite.runpytest("--fail-on-skip", "-k", "runs or expected")
    r.assert_outcomes(passed=1, xfailed=1)
    assert r.ret == 0


def test_slow_and_server_tests_get_the_long_timeout(pytester):
    pytester.makeconftest(CONFTEST)
    pytester.makeini(INI)
    pytester.makepyfile(test_limits="""
        import pytest

        def limit(request):
            m = request.node.get_closest_marker("timeout")
            return m.args[0] if m else request.config.getini("timeout")

        def test_fast(request):
            assert float(limit(request)) == 300

        @pytest.mark.slow
        def test_slow(request):
            assert limit(request) == 1800

        @pytest.mark.server
        def test_server(request):
            assert limit(request) == 1800

        @pytest.mark.slow
        @pytest.mark.timeout(5)
        def test_own_limit_wins(request):
            assert limit(request) == 5
    """)
    pytester.runpytest().assert_outcomes(passed=4)


def test_the_timeout_stops_a_hung_test(pytester):
    pytester.makeconftest(CONFTEST)
    pytester.makeini(INI)
    pytester.makepyfile(test_hang="""
        import time
        import pytest

        @pytest.mark.timeout(1)
        def test_hangs():
            time.sleep(30)
    """)
    r = pytester.runpytest_subprocess()
    r.assert_outcomes(failed=1)
    r.stdout.fnmatch_lines(["*Timeout*"])


def test_a_modules_mlflow_store_addresses_do_not_reach_the_next_module(pytester):
    """What vip.tracking sets (mlflow's URIs and their environment variables) in one module's
    tests is gone in the next module, in the same process, even after resetting them to ""."""
    pytester.makeconftest(CONFTEST)
    pytester.makeini(INI)
    pytester.makepyfile(
        test_a_sets="""
        import os
        import mlflow

        def test_sets(tmp_path):
            mlflow.set_tracking_uri(f"sqlite:///{tmp_path}/a.db")
            mlflow.set_registry_uri(f"sqlite:///{tmp_path}/a.db")
            mlflow.set_registry_uri("")  # what a test's clean-up does: the variable stays

        def test_a_later_test_of_the_module_still_sees_it():
            assert "a.db" in os.environ["MLFLOW_REGISTRY_URI"]
            assert "a.db" in mlflow.get_tracking_uri()
        """,
        test_b_reads="""
        import os
        import mlflow

        def test_reads():
            assert "MLFLOW_REGISTRY_URI" not in os.environ
            assert "MLFLOW_TRACKING_URI" not in os.environ
            assert "a.db" not in mlflow.get_registry_uri()
            assert "a.db" not in mlflow.get_tracking_uri()
        """)
    pytester.runpytest().assert_outcomes(passed=3)
