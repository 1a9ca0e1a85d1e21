"""Every command the README shows runs in a test, at smoke size where it trains or sweeps.

How: the README's commands are read from the file itself (fenced code lines and inline code spans
that start with `make` or `python`), and each must have an entry in `HOW` — a test that fails
when the README gains a command nobody runs. Each entry runs the README's own words with smoke-size
overrides appended (never replacing what the README says): the fast ones here in a scratch
directory, the ones that train or sweep in `test_make_pipeline` (slow, `make test-slow`), in a
scratch copy of the repository, in the README's order (data → models → pilots → grid → report,
the human study on the models it trained). Two commands are the test runners themselves
(`make test` is what CI runs; `make test-slow` runs this file's slow test), so they are checked for
what they run, not run from inside the suite.
"""
from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
ENV = {**os.environ, "MLFLOW_DISABLE_TELEMETRY": "true", "HYDRA_FULL_ERROR": "0",
       "SDL_VIDEODRIVER": "dummy", "SDL_AUDIODRIVER": "dummy", "MPLBACKEND": "Agg", "PYTHONUNBUFFERED": "1"}
TINY_RUN = ["trial.duration_s=2"]  # a sweep or cell at smoke size: 2-s trials
HEADLESS_PLAY = ["headless=true", "clock=fake", "prompts=false", "duration_s=1", "input.device=keyboard"]
# A simulated person plays the study's sessions (a keyboard nobody presses would never balance)
STUDY_PLAY = ["headless=true", "clock=fake", "prompts=false", "study.trial_duration_s=1", "study.trials_per_task=1",
              "input.device=policy", "input.pilot={_target_:vip.policies.analytic.PDPilot}"]
# The simulated study (analytic assistants, no training) at its smallest: 2 participants (each of
# its two assistants coached in session 1), 1-s trials
TINY_STUDY = ["study.simulation.participants=2", "study.trial_duration_s=1", "study.trials_per_task=1",
              "finetune.evaluate.n_trials=1", "finetune.evaluate.duration_s=2"]

# README command → (where it runs, smoke-size additions). "fast": here; "pipeline": in the slow
# chain (the additions are make variables or Hydra overrides); "runner": a test runner (see above).
HOW: dict[str, tuple[str, list[str]]] = {
    "python -m vip.run pilot=pd assistant=pd": ("fast", TINY_RUN),
    "python -m vip.run -m pilot=pd assistant=none,pd trial.seed=0,1,2": ("fast", TINY_RUN),
    "python -m vip.run -m experiment=smoke": ("fast", TINY_RUN),
    "python -m vip.run --cfg job": ("fast", []),
    "python -m vip.run --help": ("fast", []),
    "python -m vip.run -m pilot=pd,human_good 'assistants=[none,pd]'": ("fast", TINY_RUN),
    "python -m vip.run 'pilots=[pd,human_good]' 'assistants=[none,pd]'": ("fast", TINY_RUN),
    "python -m vip.run trial.acceptance_prob=1.5": ("fast-error", []),
    "python -m vip.play": ("fast", HEADLESS_PLAY),
    "python -m vip.play display.mode=pendulum input.device=keyboard": ("fast", HEADLESS_PLAY),
    "python -m vip.play mode=assisted assistant=pd n_trials=3": ("fast", HEADLESS_PLAY),
    "python -m vip.hitl_sim execute=ref": ("fast", TINY_STUDY),
    "python -m vip.tracking ui-url --pilot bad_vip": ("fast", []),
    "python -m vip.select_pilots --help": ("fast", []),
    "make": ("fast", []),
    "make help": ("fast", []),
    "make setup": ("fast", []),
    "make test": ("runner", []),
    "make test-slow": ("runner", []),
    "make test-server": ("runner", []),
    # the slow chain, in this order: the main job at smoke size first, then the steps it is made of
    "make reproduce": ("pipeline", ["DATA_SIZE=quick", "GRID_TRIALS=1", "RUN_ARGS=trial.n_trials=1 trial.duration_s=2"]),
    "python -m vip.data.generate": ("pipeline", ["size=quick", "out_dir=outputs/generate-check"]),
    "python -m vip.data.generate physics@mars_physics=mars": ("pipeline", ["size=quick", "out_dir=outputs/generate-mars"]),
    "python -m vip.train -m experiment=dl_zoo": ("pipeline", []),
    "python -m vip.train -m experiment=rl_zoo_and_crash": ("pipeline", []),
    "python -m vip.train model=crash/gru profile=quick": ("pipeline", []),
    "make models": ("pipeline", []),
    "make models pilots": ("pipeline", []),
    "python -m vip.select_pilots": ("pipeline", []),
    "python -m vip.run -m experiment=digital_twins trial.n_trials=10": ("pipeline", TINY_RUN),
    "python -m vip.run -m experiment=digital_twins_sensitivity": ("pipeline", ["trial.n_trials=1", *TINY_RUN]),
    "python -m vip.report": ("pipeline", []),
    "python -m vip.play +study=human_ai session=1 participant=P01": ("pipeline", STUDY_PLAY),
    "python -m vip.finetune assistant=A data=outputs/human_ai": ("pipeline", []),
    "python -m vip.play +study=human_ai session=2 participant=P17": ("pipeline", [*STUDY_PLAY, "survey=false"]),
    "python -m vip.report study=human_ai": ("pipeline", []),
    "make hitl-sim": ("pipeline", []),
    "make reproduce PROFILE=paper": ("pipeline-dry", []),
    "make bench": ("pipeline-dry", []),
    "make ui": ("pipeline-dry", []),
    "make smoke": ("pipeline-dry", []),
    "make pilots": ("pipeline-dry", []),
    "make grid": ("pipeline-dry", []),
    "make grid-full": ("pipeline-dry", []),
    "make sensitivity": ("pipeline-dry", []),
    "make rules": ("pipeline-dry", []),
    "make report": ("pipeline-dry", []),
    "make data-report": ("pipeline-dry", []),
    "make server": ("pipeline-dry", []),
    "make server-stop": ("pipeline-dry", []),
}
# "pipeline-dry": long-running or server commands whose recipe is checked with `make -n` in the
# chain; each is exercised for real elsewhere: `make reproduce PROFILE=paper` is the quick chain
# at the paper's budgets, `make ui`/`make server` start servers (tests/test_scale_out.py runs the
# tracking server; the UI test opens the UI), `make bench` runs benchmarks (they print, never assert);
# `make smoke`, `make grid`, `make sensitivity`, `make rules`, `make pilots` and `make report` are steps that
# `make reproduce` (or their `python -m` lines) run for real, `make grid-full` is the appendix grid,
# `make data-report` the calibration (its report runs in tests/test_data_synthetic.py, slow).


def readme_commands(text: str) -> list[str]:
    """The commands the README shows, in order, each once (a `$ ` prompt and trailing comments removed)."""
    found: list[str] = []
    fenced = False
    for line in text.splitlines():
        if line.startswith("```"):
            fenced = not fenced
            continue
        candidates = ([line] if fenced else []) + re.findall(r"`([^`]+)`", line)
        for c in candidates:
            c = re.sub(r"^\$\s+", "", c.strip())
            c = re.sub(r"\s+#.*$", "", c).strip()
            if re.match(r"^(make(\s|$)|python -m )", c) and c not in found:
                found.append(c)
    return found


def test_every_readme_command_has_a_test():
    cmds = readme_commands(README.read_text())
    assert len(cmds) >= 20, cmds  # the parser still finds the README's commands
    missing = [c for c in cmds if c not in HOW]
    assert not missing, f"README commands no test runs (add them to HOW): {missing}"
    stale = [c for c in HOW if c not in cmds]
    assert not stale, f"HOW lists commands the README no longer shows: {stale}"


def test_the_test_runners_run_what_the_readme_says():
    make = (ROOT / "Makefile").read_text()
    assert re.search(r"^PARALLEL_TESTS := -n auto --dist loadfile\s*$", make, re.M)  # one process per core
    assert re.search(r"^test: setup.*\n\t\$\(PY\) -m pytest -q \$\(PARALLEL_TESTS\)\s*$", make, re.M)
    assert re.search(r"^test-slow: setup.*\n\t\$\(PY\) -m pytest -q \$\(PARALLEL_TESTS\) -m \"slow or not slow\"",
                     make, re.M)
    assert "make test\n" in (ROOT / ".ci" / "run").read_text()
    assert "make test-server" in (ROOT / ".ci" / "run").read_text()


def argv(cmd: str, extra: list[str]) -> list[str]:
    """The README's words (with this interpreter for `python`) plus the smoke-size additions."""
    words = shlex.split(cmd)
    if words[0] == "python":
        words[0] = sys.executable
    return words + list(extra)


def run(cmd: str, extra: list[str], cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    r = subprocess.run(argv(cmd, extra), cwd=cwd, env=ENV, capture_output=True, text=True, timeout=timeout)
    return r


def repo_copy(tmp_path: Path) -> Path:
    """The tracked files in a scratch directory, sharing this checkout's .venv.

    `make setup` runs here first: a copy whose stamp did not match would reinstall the shared
    .venv from the copy (and leave the editable install pointing at a directory about to go)."""
    subprocess.run(["make", "setup"], cwd=ROOT, env=ENV, capture_output=True, check=True, timeout=1800)
    dest = tmp_path / "repo"
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT, capture_output=True,
                           text=True, check=True).stdout.split()
    for f in files:
        src = ROOT / f
        (dest / f).parent.mkdir(parents=True, exist_ok=True)
        if src.is_symlink():  # conf/experiment → ../experiments
            (dest / f).symlink_to(os.readlink(src))
        elif src.is_file():
            shutil.copy2(src, dest / f)
    (dest / ".venv").symlink_to(ROOT / ".venv")
    return dest


FAST = [c for c, (kind, _) in HOW.items() if kind.startswith("fast")]


@pytest.fixture(scope="module")
def scratch_repo(tmp_path_factory):
    if not (ROOT / ".venv" / "bin" / "python").exists():
        pytest.skip("no .venv in this checkout (make setup creates it)")
    return repo_copy(tmp_path_factory.mktemp("readme"))


@pytest.mark.parametrize("cmd", FAST)
def test_readme_command(cmd, scratch_repo):
    kind, extra = HOW[cmd]
    r = run(cmd, extra, scratch_repo)
    out = r.stdout + r.stderr
    if kind == "fast-error":
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, out[-2000:]
        return
    assert r.returncode == 0, out[-3000:]
    if cmd in ("make", "make help"):
        assert "reproduce" in r.stdout and "test" in r.stdout


PIPELINE = [c for c, (kind, _) in HOW.items() if kind.startswith("pipeline")]


@pytest.mark.slow
def test_make_pipeline(tmp_path):
    """The README's training, sweeping and study commands, in order, in one scratch repository."""
    repo = repo_copy(tmp_path)
    for cmd in PIPELINE:
        kind, extra = HOW[cmd]
        if kind == "pipeline-dry":
            r = run(cmd.replace("make", "make -n", 1), extra, repo, timeout=120)
        else:
            print(f"[readme] {cmd} {' '.join(extra)}", flush=True)
            r = run(cmd, extra, repo, timeout=1700)
        assert r.returncode == 0, f"{cmd}: exit {r.returncode}\n{(r.stdout + r.stderr)[-4000:]}"
        if cmd == "make reproduce":
            assert (repo / "outputs" / "reports" / "paper_agreement.md").exists()
            kinds = experiment_kinds(repo)  # the grid's cells in an experiment of their own, no training there
            assert kinds["digital_twins"] == kinds["digital_twins_sensitivity"] == {"cell", "sweep"}, kinds
            assert {"train", "select_pilots"} <= kinds["training"] and "cell" not in kinds["training"], kinds
            assert kinds["reports"] == {"report"}, kinds


def experiment_kinds(repo: Path) -> dict[str, set[str]]:
    """Each experiment of a scratch repository's store that holds runs → their kinds (`vip.kind`)."""
    script = ("import json, mlflow; c = mlflow.MlflowClient('sqlite:///outputs/mlflow.db'); print(json.dumps("
              "{e.name: sorted({r.data.tags.get('vip.kind', '') for r in c.search_runs([e.experiment_id], "
              "max_results=5000)}) for e in c.search_experiments()}))")
    r = subprocess.run([sys.executable, "-c", script], cwd=repo, env=ENV, capture_output=True, text=True,
                       check=True, timeout=300)
    return {name: set(kinds) for name, kinds in json.loads(r.stdout.strip().splitlines()[-1]).items() if kinds}
