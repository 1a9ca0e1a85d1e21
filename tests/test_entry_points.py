"""Every command prints its help, and an unreachable tracking server is one line, not a hang."""
import os
import re
import socket
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
import yaml

from vip.cli import help_template

ROOT = Path(__file__).resolve().parent.parent
ENV = {**os.environ, "MLFLOW_DISABLE_TELEMETRY": "true", "SDL_VIDEODRIVER": "dummy", "SDL_AUDIODRIVER": "dummy"}


def entry_points() -> list[str]:
    """Every `python -m vip....` module (those with a __main__ block, and packages' __main__)."""
    mods = []
    for path in sorted((ROOT / "vip").rglob("*.py")):
        if 'if __name__ == "__main__"' in path.read_text() or path.name == "__main__.py":
            parts = path.relative_to(ROOT).with_suffix("").parts
            mods.append(".".join(parts[:-1] if path.name == "__main__.py" else parts))
    return mods


def run(cwd, module, *args, env=None):
    return subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, env=env or ENV, capture_output=True,
                          text=True, timeout=300)


def test_every_entry_point_prints_its_help(tmp_path):
    mods = entry_points()
    assert {"vip.run", "vip.train", "vip.finetune", "vip.hitl_sim", "vip.report", "vip.play"} <= set(mods)
    with ThreadPoolExecutor(max_workers=2) as pool:
        results = dict(zip(mods, pool.map(lambda m: run(tmp_path, m, "--help"), mods)))
    for mod, r in results.items():
        assert r.returncode == 0 and r.stdout.strip(), f"{mod}: {r.stderr[-1500:]}"
        assert "Traceback" not in r.stderr, f"{mod}: {r.stderr[-1500:]}"
    for mod, example in EXAMPLES.items():  # the project's own help, not Hydra's default page
        assert f"\n  {example}" in results[mod].stdout, f"{mod}: {results[mod].stdout[-1500:]}"
        assert "powered by Hydra" not in results[mod].stdout.lower(), mod
    assert "model       required: dl/mlp" in results["vip.train"].stdout  # printed while `model` is unset
    assert "study      hitl_sim (default" in results["vip.hitl_sim"].stdout
    assert not (tmp_path / "outputs").exists()


EXAMPLES = {
    "vip.run": "python -m vip.run pilot=pd assistant=pd",
    "vip.report": "python -m vip.report study=human_ai study.out_dir=outputs/human_ai",
    "vip.play": "python -m vip.play display.mode=pendulum input.device=keyboard",
    "vip.data.generate": "python -m vip.data.generate size=quick out_dir=/tmp/data",
    "vip.train": "python -m vip.train model=rl/sac profile=quick",
    "vip.finetune": "python -m vip.finetune assistant=A data=outputs/human_ai",
    "vip.hitl_sim": "python -m vip.hitl_sim study.simulation.participants=2 study.trial_duration_s=5",
    "vip.select_pilots": "python -m vip.select_pilots profile=paper",
}


@pytest.mark.parametrize("config_name", ["config", "train", "report", "play", "generate", "finetune",
                                         "select_pilots"])
def test_the_help_of_a_primary_config_names_each_of_its_config_groups(config_name):
    """The help templates list groups by hand (Hydra's $APP_CONFIG_GROUPS lists every group of
    conf/, most of which a command never reads): one left out is caught here."""
    text = help_template(str(ROOT / "conf"), config_name)
    assert text is not None and "$" not in text
    defaults = yaml.safe_load((ROOT / "conf" / f"{config_name}.yaml").read_text())["defaults"]
    groups = [k.removeprefix("optional ") for d in defaults if isinstance(d, dict) for k in d
              if not k.startswith("override ")]
    groups += [k.removeprefix("override ") for d in defaults if isinstance(d, dict) for k in d
               if k.startswith("override hydra/launcher")]
    for group in groups:
        assert re.search(rf"^ +{re.escape(group)} ", text, re.M), f"{config_name}: {group} is not in its --help"


def closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]  # closed when the socket is: nothing listens there


@pytest.mark.parametrize("module, args", [
    ("vip.run", ["tracking=server", "assistant=sac"]),           # names a registered model
    ("vip.run", ["-m", "tracking=server", "assistant=none,pd"]),  # a sweep, no model
    ("vip.train", ["tracking=server", "model=rl/sac"]),
])
def test_an_unreachable_tracking_server_is_one_line_naming_it(tmp_path, module, args):
    uri = f"http://127.0.0.1:{closed_port()}"
    r = run(tmp_path, module, *args, env={**ENV, "VIP_TRACKING_URI": uri})
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert lines == [f"{module}: error: tracking.uri='{uri}' is unreachable ([Errno 111] Connection refused): "
                     "expected a running MLflow tracking server (make server starts one; tracking=server reads "
                     "VIP_TRACKING_URI)"], r.stderr
    assert not (tmp_path / "outputs").exists()


def test_an_unreachable_registry_is_not_a_missing_model(tmp_path, monkeypatch):
    uri = f"http://127.0.0.1:{closed_port()}"
    r = run(tmp_path, "vip.run", "assistant=sac", env={**ENV, "VIP_REGISTRY_URI": uri})
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"vip.run: error: tracking.registry_uri='{uri}' is unreachable")
    assert "not registered" not in r.stderr

    # asked directly (the server gone after the preflight): unavailable, not "train it with ..."
    import mlflow

    from vip import registry

    monkeypatch.setenv("MLFLOW_HTTP_REQUEST_MAX_RETRIES", "0")
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path}/mlflow.db")
    try:
        with pytest.raises(registry.ModelNotRegistered, match="train it with: python -m vip.train model=rl/sac"):
            registry.resolve("models:/vip-rl-sac@quick", "python -m vip.train model=rl/sac")
        mlflow.set_registry_uri(uri)
        with pytest.raises(registry.RegistryUnavailable, match=r"could not be asked .*Connection refused"):
            registry.resolve("models:/vip-rl-sac@quick", "python -m vip.train model=rl/sac")
    finally:
        mlflow.set_registry_uri("")
        mlflow.set_tracking_uri("")


@pytest.mark.parametrize("module, args, message", [
    ("vip.server", ["start", "--root", "{file}/x"], "vip.server: error: --root '{file}/x' is invalid: Not a directory: {file}/x"),
    ("vip.data.generate", ["size=quick", "out_dir={file}/x"],
     "vip.data.generate: error: out_dir='{file}/x' is invalid: Not a directory: {file}/x"),
])
def test_an_output_folder_that_cannot_be_created_is_one_line(tmp_path, module, args, message):
    file = tmp_path / "a_file"
    file.write_text("")
    r = run(tmp_path, module, *(a.format(file=file) for a in args))
    assert r.returncode == 2 and r.stderr.strip() == message.format(file=file), r.stderr[-2000:]
