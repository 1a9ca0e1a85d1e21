"""The pilot selection's command line and its link to the pilots: the twin card.

The card (vip.policies.twin_card) is how the spread the selection chose reaches the twin pilots;
these tests fly real networks from a real MLflow store in a scratch directory.
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import mlflow
import pytest
import torch
import yaml
from mlflow.tracking import MlflowClient

from vip import registry, tracking
from vip.config import build_policy
from vip.models.recurrent import build
from vip.policies.dl import dl_policy
from vip.policies.twin_card import TwinCard, TwinCardError, twin_card
from vip.select_pilots import main
from vip.twins.fidelity import GROUPS
from vip.twins.fit import point_role

ROOT = Path(__file__).resolve().parent.parent
ENV = {**os.environ, "MLFLOW_DISABLE_TELEMETRY": "true", "HYDRA_FULL_ERROR": "0"}
torch.set_num_threads(1)


def zoo_network(subset: str, seed: int):
    """An untrained mixture-head MLP shaped like a zoo model (a twin samples from it)."""
    torch.manual_seed(seed)
    m = build("mlp", window_s=0.2, sample_rate_hz=50.0, head="mixture", subset=subset, source="mars").eval()
    m.fit_normalization([0.0, 0.0, 0.0], [0.2, 0.5, 0.3], 0.0, 0.3)
    return m


def store_at(root: Path) -> tuple[str, list[str]]:
    """A store in `root`: (experiment id of the test's own runs, the overrides that name it)."""
    uri, art = f"sqlite:///{root}/mlflow.db", str(root / "art")
    exp = tracking.prepare_store({"uri": uri, "artifact_root": art, "experiment": "test"})
    return exp, [f"tracking.uri={uri}", f"tracking.artifact_root={art}"]


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    return store_at(tmp_path_factory.mktemp("mlflow"))[0]


def pilot_section(option: str) -> dict:
    return yaml.safe_load((ROOT / "conf" / "pilot" / f"{option}.yaml").read_text())


def test_the_spread_a_selection_chose_reaches_the_twin_pilot(store):
    with mlflow.start_run(experiment_id=store):
        mv = registry.log_torch(zoo_network("good", 1), "vip-dl-mlp-good-w0.2-mars")
    for spread in (0.625, 0.1234567):  # a spread {:g} would round is written in full
        point_role("vip-twin-good-mars", "good_mars", mv, spread)
        card = twin_card("models:/vip-twin-good-mars@good_mars")
        assert card == TwinCard(network=f"{mv.name}/{mv.version}", spread=spread)
        pilot = build_policy(pilot_section("good_mars"), "pilot")  # the shipped config: `spread: null`
        assert pilot.stochastic and pilot.spread == spread
    tags = MlflowClient().get_model_version_by_alias("vip-twin-good-mars", "good_mars").tags
    assert set(tags) == {"network", "spread"}
    # only `spread: null` reads the card: a number is used as it is, a zoo network has no card
    assert dl_policy("models:/vip-twin-good-mars@good_mars", stochastic=True, spread=0.5).spread == 0.5
    assert dl_policy(f"models:/{mv.name}/{mv.version}", stochastic=True).spread == 1.0
    with pytest.raises(TwinCardError, match="field 'network' is missing"):
        dl_policy(f"models:/{mv.name}/{mv.version}", stochastic=True, spread=None)


BAD_CARDS = [({"network": "vip-dl-mlp-good-w0.2-mars/1"}, "field 'spread' is missing"),
             ({"spread": "0.75"}, "field 'network' is missing"),
             ({"network": "vip-dl-mlp-good-w0.2-mars/1", "spread": "wide"}, "spread='wide': expected a number ≥ 0"),
             ({"network": "vip-dl-mlp-good-w0.2-mars/1", "spread": "-1"}, "spread=-1.0: expected a number ≥ 0"),
             ({"network": "vip-dl-mlp-good-w0.2-mars", "spread": "1"},
              "network='vip-dl-mlp-good-w0.2-mars': expected <name>/<version>")]


def test_a_missing_or_invalid_twin_card_is_one_line_naming_the_model_and_the_field(store):
    with mlflow.start_run(experiment_id=store):
        mv = registry.log_torch(zoo_network("good", 1), "vip-dl-mlp-good-w0.2-mars")
    client = MlflowClient()
    point_role("vip-twin-good-mars", "good_mars", mv, 1.0)  # the role exists; each case is a newer version
    for tags, field in BAD_CARDS:
        rv = client.create_model_version("vip-twin-good-mars", source=mv.source, run_id=mv.run_id, tags=tags,
                                         **({"model_id": mv.model_id} if getattr(mv, "model_id", None) else {}))
        client.set_registered_model_alias("vip-twin-good-mars", "good_mars", rv.version)
        with pytest.raises(TwinCardError) as e:
            build_policy(pilot_section("good_mars"), "pilot")
        msg = str(e.value)
        assert "\n" not in msg and field in msg, msg
        assert msg.startswith("twin card of 'models:/vip-twin-good-mars@good_mars' "
                              f"(version vip-twin-good-mars/{rv.version}): "), msg
        assert isinstance(e.value, registry.ModelNotRegistered)  # reported as a missing model is: one line


def run(cwd: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "vip.select_pilots", *args], cwd=cwd, env=ENV,
                          capture_output=True, text=True, timeout=600)


def test_help_is_the_projects_page(tmp_path):
    r = run(tmp_path, "--help")
    assert r.returncode == 0, r.stderr[-2000:]
    assert "\n  python -m vip.select_pilots profile=paper\n" in r.stdout
    assert "powered by Hydra" not in r.stdout.lower() and "Traceback" not in r.stderr
    assert not (tmp_path / "outputs").exists()


@pytest.mark.parametrize("args, message", [
    (["n_trials=0"], "n_trials=0 is invalid: expected a whole number ≥ 1"),
    (["spreads=[1,-0.5]"], "spreads=[1, -0.5] is invalid: expected a non-empty list of numbers ≥ 0"),
    (["profile=fast"], "profile='fast' is invalid: expected one of quick, paper"),
    (["stages=[select,fit]"], "stages=['select', 'fit'] is invalid"),
    (["n_trail=3"], "n_trail is not a known key"),
    (["--profile", "paper"], "--profile is no longer an option: settings are key=value, here profile=paper"),
    (["-o", "data.vip.path=/x.csv"], "here data.vip.path=/x.csv"),
])
def test_a_bad_override_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys, args, message):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as e:
        main(args)
    lines = capsys.readouterr().err.strip().splitlines()
    assert e.value.code == 2 and len(lines) == 1, lines
    assert lines[0].startswith("vip.select_pilots: error: ") and message in lines[0], lines[0]
    assert not (tmp_path / "outputs").exists()


def test_a_bad_override_on_the_command_line_is_one_line_and_exit_2(tmp_path):
    r = run(tmp_path, "confirm_top=0")
    assert r.returncode == 2 and r.stderr.strip() == ("vip.select_pilots: error: confirm_top=0 is invalid: "
                                                      "expected a whole number ≥ 1"), r.stderr[-2000:]
    assert not (tmp_path / "outputs").exists()


def test_a_selection_registers_each_twin_with_the_spread_it_chose(tmp_path):
    """`select` + `fidelity` on a zoo of three untrained networks at smoke size: each MARS twin
    role gets a card whose spread is the one the report says was chosen, and the pilot config flies it."""
    exp, store_args = store_at(tmp_path)
    with mlflow.start_run(experiment_id=exp):
        for seed, g in enumerate(GROUPS):
            registry.log_torch(zoo_network(g, seed), f"vip-dl-mlp-{g}-w0.2-mars")
    report = tmp_path / "reports" / "pilot_selection.md"
    r = run(tmp_path, "stages=[select,fidelity]", "n_trials=1", "confirm_trials=1", "confirm_top=1",
            "duration_s=2", "spreads=[1,0.5]", "jobs=1", f"report={report}", *store_args)
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    text = report.read_text()
    client = MlflowClient()
    for g in GROUPS:
        chosen = re.search(rf"^\| {g} \| MLP-\w-0\.2 \(`(\S+)` v(\d+), spread ([0-9.]+)\)", text, re.M)
        assert chosen, text
        card = twin_card(f"models:/vip-twin-{g}-mars@{g}_mars")
        assert card == TwinCard(network=f"{chosen[1]}/{chosen[2]}", spread=float(chosen[3]))
        assert build_policy(pilot_section(f"{g}_mars"), "pilot").spread == card.spread
        assert str(client.get_model_version_by_alias(chosen[1], f"{g}_mars").version) == chosen[2]
        assert re.search(rf"^\| {g}_mars \| twin \|", text, re.M)  # and its fidelity is reported
    (run_,) = client.search_runs([client.get_experiment_by_name("training").experiment_id],
                                 "tags.`vip.kind` = 'select_pilots'")
    assert run_.data.params["stages"] == "select,fidelity" and run_.data.params["physics"] == "pyvip"
    assert "[vip] report: " in r.stdout
    # the same inputs again: skipped, its report put back; force=true, or a moved alias, flies again
    args = ["stages=[select,fidelity]", "n_trials=1", "confirm_trials=1", "confirm_top=1", "duration_s=2",
            "spreads=[1,0.5]", "jobs=1", f"report={report}", *store_args]
    report.unlink()
    again = run(tmp_path, *args)
    assert again.returncode == 0 and "already FINISHED" in again.stdout and "[vip] solo" not in again.stdout, \
        (again.stdout + again.stderr)[-3000:]
    assert report.read_text() == text and report.with_name("pilot_features.csv").is_file()
    forced = run(tmp_path, *args, "force=true")
    assert forced.returncode == 0 and "already FINISHED" not in forced.stdout and "[vip] solo" in forced.stdout
    assert run(tmp_path, *args).stdout.count("already FINISHED") == 1
    good = client.get_model_version_by_alias("vip-twin-good-mars", "good_mars")
    other = client.create_model_version("vip-twin-good-mars", source=good.source, run_id=good.run_id, tags=good.tags,
                                        **({"model_id": good.model_id} if getattr(good, "model_id", None) else {}))
    client.set_registered_model_alias("vip-twin-good-mars", "good_mars", other.version)
    moved = run(tmp_path, *args)
    assert "already FINISHED" not in moved.stdout and "[vip] solo" in moved.stdout
    assert run(tmp_path, *args, "n_trials=2").stdout.count("already FINISHED") == 0  # other settings: other key


def _trained_selection(root: Path, data: Path, jobs: int) -> tuple[dict, str]:
    """`twins` + `assistant` at smoke size in a store of its own, trained and flown by `jobs`
    processes → ({role or instance: (network, spread, test MAE, weights)}, the lines the VIP twins
    printed)."""
    root.mkdir()
    exp, store_args = store_at(root)
    with mlflow.start_run(experiment_id=exp):
        for seed, g in enumerate(GROUPS):  # the MARS twins, as a select stage leaves them
            mv = registry.log_torch(zoo_network(g, seed), f"vip-dl-mlp-{g}-w0.2-mars")
            point_role(f"vip-twin-{g}-mars", f"{g}_mars", mv, 1.0)
    data_args = [f"data.mars.path={data}/mars/data_all.csv",
                 f"data.mars.proficiency_path={data}/mars/overall_proficiency.csv",
                 f"data.vip.path={data}/vip/vip_data_all.csv",
                 f"data.vip.proficiency_path={data}/vip/vip_overall_proficiency.csv"]
    r = run(root, "stages=[twins,assistant]", "n_trials=1", "confirm_trials=1", "confirm_top=1",
            "duration_s=2", "spreads=[1,0.5]", "people_per_group=2", "vip_candidates=1", f"jobs={jobs}",
            'train_overrides=["model.budget.quick.max_epochs=1","model.budget.quick.samples_per_epoch=5000"]',
            f"report={root}/pilot_selection.md", *store_args, *data_args)
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    client = MlflowClient()  # of this store: store_at pointed MLflow at it
    out = {}
    for g in GROUPS:
        card = twin_card(f"models:/vip-twin-{g}-vip@{g}_vip")
        mv = registry.resolve(f"models:/{card.network}")
        out[f"{g}_vip"] = (card.network, card.spread, client.get_run(mv.run_id).data.metrics["test_mae"],
                           registry.load_torch(f"models:/{card.network}").state_dict())
    (instance,) = client.search_model_versions("name = 'vip-dl-mlp-good-w0.2-mars' and tags.instance = 'assistant'")
    out["assistant"] = (instance.version, None, client.get_run(instance.run_id).data.metrics["test_mae"],
                        registry.load_torch(f"models:/{instance.name}/{instance.version}").state_dict())
    return out, "\n".join(sorted(l for l in r.stdout.splitlines() if re.match(r"\[vip\] \w+_vip ", l)))


def test_the_twins_and_the_assistant_instance_train_side_by_side_with_the_numbers_of_one_process(tmp_path):
    """The twins and assistant stages' four trainings (a VIP twin per group, the Good assistant
    instance) run in `jobs` processes at once: every model, spread and printed figure is the one
    a single process gives."""
    data = tmp_path / "data"
    gen = subprocess.run([sys.executable, "-m", "vip.data.generate", "size=quick", f"out_dir={data}"],
                         cwd=tmp_path, env=ENV, capture_output=True, text=True, timeout=300)
    assert gen.returncode == 0, gen.stderr[-2000:]
    one, one_lines = _trained_selection(tmp_path / "one", data, jobs=1)
    two, two_lines = _trained_selection(tmp_path / "two", data, jobs=2)
    assert one_lines == two_lines and one_lines.count("_vip →") == 3, one_lines
    assert one.keys() == two.keys() == {"good_vip", "med_vip", "bad_vip", "assistant"}
    for k in one:
        assert one[k][:3] == two[k][:3], k
        assert all(torch.equal(one[k][3][n], two[k][3][n]) for n in one[k][3]), k
