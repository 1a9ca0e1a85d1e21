"""Preflight: every job of a sweep is composed and validated before anything runs."""
import pandas as pd
import pytest

from vip.cli import expand, preflight, split_args
from vip.config import ConfigError, validate
from vip.run import CONF_DIR
from vip.tables import latex, markdown
from vip.training.job import validate_train


@pytest.mark.parametrize("app, argv, jobs", [
    ("config", ["-m", "experiment=smoke"], 6),
    ("config", ["-m", "experiment=smoke", "trial.seed=4"], 2),  # a command-line value wins over the sweep's
    ("config", ["-m", "experiment=digital_twins"], 132),
    ("config", ["-m", "experiment=digital_twins_full"], 162),
    ("config", ["pilot=pd", "assistants=[none,pd]", "responses=[lagged_0.4,ref_20,immediate]"], 6),
    ("config", ["-m", "pilot=pd", "assistant=none,pd", "trial.seed=range(3)"], 6),
    ("train", ["-m", "experiment=dl_zoo"], 40),  # `model: ???` filled only by the sweep
    ("config", ["trial.n_trials=5"], 1),
])
def test_every_job_is_composed(app, argv, jobs):
    check = validate if app == "config" else validate_train
    assert preflight(CONF_DIR, app, argv, check) == jobs


def test_rl_zoo_jobs_and_its_data_check(tmp_path):
    missing = tmp_path / "absent.csv"
    with pytest.raises(ConfigError, match="data.mars.path=.* file not found"):
        preflight(CONF_DIR, "train", ["-m", "experiment=rl_zoo", f"data.mars.path={missing}"], validate_train)
    present = tmp_path / "data_all.csv"
    present.write_text("")
    prof = tmp_path / "overall_proficiency.csv"
    prof.write_text("")
    argv = ["-m", "experiment=rl_zoo", f"data.mars.path={present}", f"data.mars.proficiency_path={prof}"]
    assert preflight(CONF_DIR, "train", argv, validate_train) == 5
    argv[1] = "experiment=rl_zoo_and_crash"  # make models: the 5 assistants + the crash predictor
    assert preflight(CONF_DIR, "train", argv, validate_train) == 6


def test_missing_mandatory_group_lists_nested_options():
    with pytest.raises(ConfigError, match=r"You must specify 'model'.*dl/lstm.*rl/sac_airl"):
        preflight(CONF_DIR, "train", [], validate_train)


def test_informational_flags_skip_validation():
    assert split_args(["--cfg", "job", "trial.seed=1"]) == (["trial.seed=1"], False, True)
    assert preflight(CONF_DIR, "config", ["--cfg", "job", "trial.acceptance_prob=7"], validate) == 0


def test_expand_is_the_product_of_sweeps():
    assert expand(["a=1,2", "b=x", "c=3,4"]) == [["a=1", "b=x", "c=3"], ["a=1", "b=x", "c=4"],
                                                ["a=2", "b=x", "c=3"], ["a=2", "b=x", "c=4"]]


def test_tables():
    df = pd.DataFrame({"crashes": [3.0, 12.0], "pct_destab": [12.345, float("nan")]},
                      index=pd.Index(["good", "bad"], name="pilot"))
    assert markdown(df).splitlines() == ["| pilot | crashes | pct_destab |", "|---|---|---|",
                                         "| good | 3 | 12.35 |", "| bad | 12 |  |"]
    assert markdown(df, index=False).splitlines()[2] == "| 3 | 12.35 |"
    assert markdown(df.iloc[:0]) == "_(no data)_"
    assert markdown(df.rename(columns={"crashes": "μ|θ| (°)"})).splitlines()[0] == r"| pilot | μ\|θ\| (°) | pct_destab |"
    tex = latex(df, "Solo pilots")
    assert r"pct\_destab" in tex and r"\caption{Solo pilots}" in tex and "good & 3 & 12.35" in tex


def _kept(argv):
    from vip.config import to_container

    out = []
    preflight(CONF_DIR, "config", argv, validate, keep=lambda o, c: out.append((o, to_container(c))))
    return out


@pytest.mark.skipif((__import__("os").cpu_count() or 1) < 2, reason="forked composition needs 2 cores")
def test_cells_composed_in_forked_processes_are_the_cells_composed_here(monkeypatch):
    import vip.cli as cli

    argv = ["pilot=pd", "assistants=[none,pd]", "responses=[lagged_0.4,ref_20,immediate]"]
    monkeypatch.setattr(cli, "PARALLEL_MIN", 10 ** 6)
    here = _kept(argv)
    monkeypatch.setattr(cli, "PARALLEL_MIN", 2)
    forked = _kept(argv)
    assert len(here) == 6 and forked == here
    with pytest.raises(ConfigError, match="assistants entry 'bogus'"):  # an error names its cell, as here
        preflight(CONF_DIR, "config", ["pilot=pd", "assistants=[none,bogus,pd]"], validate)


def test_idle_launcher_workers_are_ended_at_once():
    import os

    from joblib import Parallel, delayed
    from joblib.externals.loky import reusable_executor

    from vip.cli import end_idle_workers

    assert Parallel(n_jobs=2, backend="loky")(delayed(os.getpid)() for _ in range(4))
    workers = list(reusable_executor._executor._processes.values())
    assert workers and all(w.is_alive() for w in workers)
    end_idle_workers()
    assert not any(w.is_alive() for w in workers)
    end_idle_workers()  # nothing left to end: a no-op
