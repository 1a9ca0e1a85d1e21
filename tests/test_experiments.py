"""One MLflow experiment per study and kind of work, each tagged for the UI; model references by
alias; lookups of existing runs in the right experiment; resume keys unchanged by the spelling."""
import re
from pathlib import Path

import mlflow
import pytest
from mlflow.tracking import MlflowClient

from vip import registry, tracking
from vip.hitl_sim import compose

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("config, overrides, experiment", [
    ("config", [], "vip"),                                              # a cell of its own
    ("config", ["experiment=smoke"], "smoke"),
    ("config", ["experiment=digital_twins"], "digital_twins"),
    ("config", ["experiment=digital_twins_full"], "digital_twins"),
    ("config", ["experiment=digital_twins_sensitivity"], "digital_twins_sensitivity"),
    ("train", ["model=rl/sac"], "training"),
    ("train", ["experiment=dl_zoo", "model=dl/lstm"], "training"),
    ("play", ["+study=human_ai"], "human_ai"),
    ("play", ["+study=hitl_sim"], "hitl_sim"),
    ("finetune", ["assistant_key=A"], "human_ai"),
    ("finetune", ["study=hitl_sim", "assistant_key=A"], "hitl_sim"),
    ("report", [], "digital_twins"),                                    # what the report reads
])
def test_each_kind_of_work_has_its_experiment(config, overrides, experiment):
    assert compose(config, overrides)["tracking"]["experiment"] == experiment


def test_the_report_writes_its_run_to_reports():
    assert compose("report", [])["report_experiment"] == "reports"


def test_every_model_reference_in_conf_names_an_alias():
    refs = []
    for path in sorted((ROOT / "conf").rglob("*.yaml")):
        for line in path.read_text().splitlines():
            code = line.split("#", 1)[0]
            for m in re.finditer(r"(?<!- )\bmodel:\s*\"?([^\s\",}]+)", code):  # not a defaults-list entry
                refs.append((path.relative_to(ROOT).as_posix(), m[1]))
    assert len(refs) > 30
    bare = [(p, r) for p, r in refs if not re.fullmatch(r"models:/[\w.-]+@[\w${}]+", r)]
    assert not bare, bare
    # and they resolve: a cell config names the run's training profile
    c = compose("config", ["assistant=sac", "crash_predictor=gru", "profile=paper"])
    assert c["assistant"]["model"] == "models:/vip-rl-sac@paper"
    assert c["crash_predictor"]["model"] == "models:/vip-crash-gru@paper"


@pytest.fixture
def store(tmp_path, monkeypatch):
    # a store made without an artifact root keeps its artifacts under ./mlruns: in tmp_path, not the checkout
    monkeypatch.chdir(tmp_path)
    previous = mlflow.get_tracking_uri(), mlflow.get_registry_uri()
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    yield uri, tmp_path
    mlflow.set_tracking_uri(previous[0])
    mlflow.set_registry_uri(previous[1])


def test_every_experiment_is_tagged_for_the_runs_table(store):
    uri, tmp = store
    client = MlflowClient(uri)
    old = client.create_experiment("made_elsewhere")                  # as an earlier version or by hand
    assert tracking.EXPERIMENT_KIND not in client.get_experiment("0").tags
    new = tracking.prepare_store({"uri": uri, "artifact_root": str(tmp / "art"), "experiment": "training"})
    assert tracking.prepare_store({"uri": uri, "experiment": "made_elsewhere"}) == old
    for exp_id in ("0", old, new):  # MLflow's Default too
        assert client.get_experiment(exp_id).tags[tracking.EXPERIMENT_KIND] == tracking.KIND_VALUE


def test_training_looks_up_its_runs_also_where_a_store_of_before_kept_them(store):
    from vip.training import job

    uri, tmp = store
    legacy = tracking.prepare_store({"uri": uri, "experiment": job.LEGACY_EXPERIMENT})
    client = MlflowClient()
    run = client.create_run(legacy, tags={"vip.kind": "train", "vip.resume_key": "k1"})
    client.set_terminated(run.info.run_id, "FINISHED")
    exp_id = tracking.prepare_store({"uri": uri, "experiment": "training"})
    assert tracking.finished_run_with_key(exp_id, "k1") is None
    ids = job.lookup_experiments(exp_id)
    assert ids == [exp_id, legacy]
    assert tracking.finished_run_with_key(ids, "k1").info.run_id == run.info.run_id
    assert job.lookup_experiments(legacy) == [legacy]


def _register_pd(name: str) -> str:
    with mlflow.start_run():
        return str(registry.log_pd(name, 0.3, 0.1).version)


def test_an_alias_moves_only_forward_when_a_skipped_run_gives_it(store):
    uri, _ = store
    tracking.prepare_store({"uri": uri, "experiment": "training"})
    client = MlflowClient()
    v1, v2 = _register_pd("vip-pd-a"), _register_pd("vip-pd-a")
    run1, run2 = (client.get_model_version("vip-pd-a", v).run_id for v in (v1, v2))
    assert registry.alias_run_versions(run1, "quick") == [f"vip-pd-a/{v1}"]      # missing: set
    assert registry.alias_run_versions(run2, "quick") == [f"vip-pd-a/{v2}"]      # older: moved on
    assert registry.alias_run_versions(run1, "quick") == []                       # never back
    assert str(registry.resolve("models:/vip-pd-a@quick").version) == v2


def test_naming_the_profiles_alias_keeps_the_cells_resume_keys(store):
    """Configs said `models:/<name>` (and `vip-crash-gru`) before they said `@<profile>`: the keys of
    cells a store holds stay what they were, so a rerun skips them."""
    from vip.cells import key_view, semantic_config

    uri, _ = store
    tracking.prepare_store({"uri": uri, "experiment": "digital_twins"})
    version = _register_pd("vip-rl-x")
    registry.set_alias("vip-rl-x", "quick", version)

    def cfg(assistant_model, crash_model, **extra):
        return {"physics": {}, "trial": {"n_trials": 3}, "pilot": {"name": "pd"}, **extra,
                "assistant": {"name": "x", "model": assistant_model},
                "crash_predictor": {"name": "gru", "model": crash_model}}

    before = cfg("models:/vip-rl-x", "vip-crash-gru")
    now = cfg("models:/vip-rl-x@quick", "models:/vip-crash-gru@quick", profile="quick")
    assert semantic_config(now) == semantic_config(before)
    assert tracking.resume_key(semantic_config(now)) == tracking.resume_key(semantic_config(before))
    assert semantic_config(now)["assistant"]["resolved_model"] == f"vip-rl-x/{version}"
    # other aliases (a twin's role, a fine-tuned version) and pinned versions are keyed as written
    for model in ("models:/vip-twin-good-mars@good_mars", "models:/vip-rl-x@hitl", "models:/vip-rl-x/1"):
        assert key_view({"model": model}, "pilot", "quick") == {"model": model}


@pytest.mark.parametrize("overrides", [
    ["experiment=digital_twins", "pilot=med_mars", "assistant=rnn_g_0.2"],
    ["experiment=digital_twins_sensitivity", "pilot=good_vip", "assistant=sac", "response=onset_0.4"],
    ["pilot=pd", "assistant=pd", "trial.follow=ref"],
])
def test_a_cells_logged_config_is_the_yaml_omegaconf_writes(overrides):
    """vip.config.config_yaml skips OmegaConf's DictConfig; the file must not change for it."""
    from omegaconf import OmegaConf

    from vip.config import config_yaml

    cell = {k: v for k, v in compose("config", overrides).items() if k != "hydra"}
    odd = {"null": "null", "number": "1.0", "interpolation": "${x}", "missing": "???", "unicode": "θ 12°",
           "nested": [1, {"none": None}], "small": 1e-6, "true": "true", "empty": ""}
    for c in (cell, odd):
        assert config_yaml(c) == OmegaConf.to_yaml(OmegaConf.create(c))
