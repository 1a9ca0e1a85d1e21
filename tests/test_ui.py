"""The link `make ui` prints opens one pilot's grid cells, sorted by crash difference, in the real
MLflow UI: a small store, the UI on a free port, the page rendered by headless Chromium, and the
cells found in its DOM (run names and order). Without Chromium (Debian: `apt-get install -y
chromium`) that test is skipped with the reason; .ci/run installs it."""
import json
import math
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path
from urllib.parse import parse_qs, urlsplit

import mlflow
import pytest
from mlflow.tracking import MlflowClient

from vip import tracking
from vip.server import free_port

ROOT = Path(__file__).resolve().parent.parent
ENV = {**os.environ, "MLFLOW_DISABLE_TELEMETRY": "true", "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false"}
CHROMIUM = next((shutil.which(b) for b in ("chromium", "chromium-browser", "google-chrome") if shutil.which(b)), None)
PILOTS, ASSISTANTS = ["pd", "human_good"], ["none", "pd"]


def test_url_filters_one_pilots_cells_and_sorts_by_the_crash_difference():
    url = tracking.ui_url("7", "good_mars", base="http://host:5000/")
    parts = urlsplit(url)
    assert f"{parts.scheme}://{parts.netloc}{parts.path}" == "http://host:5000/"
    route, _, query = parts.fragment.partition("?")
    assert route == "/experiments/7/runs"
    q = {k: v[0] for k, v in parse_qs(query).items()}
    assert q == {"searchFilter": "tags.`vip.kind` = 'cell' and tags.`vip.pilot` = 'good_mars'",
                 "orderByKey": "metrics.`diff_crashes`", "orderByAsc": "true", "workflowType": "machine_learning"}


def test_the_view_link_stores_its_view_once_as_a_shared_view_of_the_experiment(tmp_path):
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    exp_id = tracking.prepare_store({"uri": uri, "artifact_root": str(tmp_path / "art"), "experiment": "digital_twins"})
    client = MlflowClient(uri)
    url = tracking.ui_view_url(client, exp_id, "good_mars", base="http://host:5000")
    assert tracking.ui_view_url(client, exp_id, "good_mars", base="http://host:5000") == url  # the same view
    route, _, query = urlsplit(url).fragment.partition("?")
    assert route == f"/experiments/{exp_id}/runs"
    q = {k: v[0] for k, v in parse_qs(query).items()}
    assert set(q) == {"viewStateShareKey", "workflowType"}  # a search in the address would win over the view
    views = {k: v for k, v in client.get_experiment(exp_id).tags.items() if k.startswith(tracking.UI_VIEW_TAG)}
    assert list(views) == [tracking.UI_VIEW_TAG + q["viewStateShareKey"]]
    view = json.loads(views[tracking.UI_VIEW_TAG + q["viewStateShareKey"]])
    assert view == {**tracking.ui_search("good_mars"), "selectedColumns": list(tracking.UI_COLUMNS)}
    other = tracking.ui_view_url(client, exp_id, "bad_vip")
    assert other != url and len([k for k in client.get_experiment(exp_id).tags if k.startswith(tracking.UI_VIEW_TAG)]) == 2


def test_make_ui_prints_the_link_for_the_store_it_serves():
    recipe = re.search(r"^ui:.*\n((?:\t.*\n)+)", (ROOT / "Makefile").read_text(), re.M)[1]
    link, serve = recipe.strip().splitlines()
    assert "-m vip.tracking ui-url --uri sqlite:///outputs/mlflow.db --base http://127.0.0.1:5000" in link
    assert "mlflow ui --backend-store-uri sqlite:///outputs/mlflow.db --host 127.0.0.1 --port 5000" in serve


def test_links_of_a_store_without_the_grid_say_so(tmp_path):
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    assert "is empty" in tracking.ui_links(uri)[0] and not (tmp_path / "mlflow.db").exists()  # nothing created
    tracking.prepare_store({"uri": uri, "artifact_root": str(tmp_path / "art"), "experiment": "smoke"})
    untagged = MlflowClient(uri).create_experiment("from_an_older_version")
    lines = tracking.ui_links(uri, base="http://127.0.0.1:5000")
    assert lines == ["MLflow UI: http://127.0.0.1:5000",
                     "  (no experiment 'digital_twins' in the store yet: make grid fills it)"]
    assert MlflowClient(uri).get_experiment(untagged).tags[tracking.EXPERIMENT_KIND] == tracking.KIND_VALUE


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    """A tiny grid in the experiment `digital_twins`: a sweep of 2 pilots × (solo, PD) → 4 cells of
    one 2-s trial each (the solo cells have no crash difference, so the order is known)."""
    tmp = tmp_path_factory.mktemp("ui")
    r = subprocess.run([sys.executable, "-m", "vip.run", "-m", f"pilots=[{','.join(PILOTS)}]",
                        f"assistants=[{','.join(ASSISTANTS)}]", "trial.n_trials=1", "trial.duration_s=2",
                        "tracking.experiment=digital_twins"],
                       cwd=tmp, env=ENV, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    return tmp


def _stop(proc: subprocess.Popen, timeout: float = 20.0) -> None:
    """End a process started in its own session and everything it started (SIGTERM, then SIGKILL)."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(timeout=timeout)
            break
        except subprocess.TimeoutExpired:
            continue
    proc.wait(timeout=timeout)


@pytest.fixture()
def ui(store):
    """`mlflow ui` over the store on a free port (as `make ui` starts it); stopped at teardown."""
    port = free_port()
    log = open(store / "ui.log", "w")
    proc = subprocess.Popen([str(Path(sys.executable).parent / "mlflow"), "ui", "--backend-store-uri",
                             f"sqlite:///{store}/outputs/mlflow.db", "--host", "127.0.0.1", "--port", str(port),
                             "--workers", "1"], cwd=store, env=ENV, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 180
        while True:
            try:
                urllib.request.urlopen(f"{base}/health", timeout=5).close()
                break
            except (urllib.error.URLError, OSError):
                assert proc.poll() is None, f"mlflow ui exited: {(store / 'ui.log').read_text()[-2000:]}"
                assert time.monotonic() < deadline, "mlflow ui did not answer within 180 s"
                time.sleep(0.5)
        yield base
    finally:
        _stop(proc)
        log.close()
        with socket.socket() as s:  # nothing is left listening
            assert s.connect_ex(("127.0.0.1", port)) != 0


def render(url: str, profile: Path, budget_ms: int) -> str:
    """The page's DOM after `budget_ms` of virtual time in headless Chromium."""
    proc = subprocess.Popen([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                             f"--user-data-dir={profile}", "--window-size=1920,1080",  # room for the columns
                             f"--virtual-time-budget={budget_ms}", "--dump-dom", url],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=180)
        return out
    finally:
        if proc.poll() is None:
            _stop(proc)


def table_rows(dom: str, experiment_id: str) -> list[dict]:
    """The rendered runs table's rows in their order: run id, run name and the shown cells' text by
    column id (the table, ag-grid, draws a row in parts — the pinned run name, the scrolling
    columns — each a `role="row"` element with the row's index and id)."""
    rows: dict[str, dict] = {}
    link = re.compile(rf'href="#/experiments/{experiment_id}/runs/([0-9a-f]{{32}})"[^>]*>(?:<span[^>]*>)?([^<]+)<')
    for part in re.split(r'(?=<div[^>]*role="row")', dom)[1:]:
        head = re.match(r'<div[^>]*row-index="(\d+)"[^>]*row-id="([0-9a-f]{32})"', part)
        if head is None:
            continue
        row = rows.setdefault(head[2], {"index": int(head[1]), "run_id": head[2], "name": None, "cells": {}})
        if (m := link.search(part)) and m[1] == head[2]:
            row["name"] = m[2]
        row["cells"].update(re.findall(r'id="cell-(.+?)-\d+" class="ag-cell-value">([^<]*)<', part))
    return sorted(rows.values(), key=lambda r: r["index"])


@pytest.mark.timeout(600)  # ~1 min on a loaded 2-core machine: the store, the UI's start, rendering
@pytest.mark.skipif(CHROMIUM is None, reason="needs Chromium for the rendered UI (Debian: apt-get install -y chromium)")
def test_the_printed_link_opens_the_pilots_cells_sorted_by_crash_difference(store, ui, tmp_path):
    uri = f"sqlite:///{store}/outputs/mlflow.db"
    r = subprocess.run([sys.executable, "-m", "vip.tracking", "ui-url", "--uri", uri, "--pilot", "human_good",
                        "--base", ui], cwd=store, env=ENV, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    lines = r.stdout.strip().splitlines()
    assert lines[0] == f"MLflow UI: {ui}" and "pilot human_good" in lines[1]
    url = lines[-1].strip()

    mlflow.set_tracking_uri(uri)
    client = MlflowClient()
    exp = client.get_experiment_by_name("digital_twins")
    assert exp.tags[tracking.EXPERIMENT_KIND] == tracking.KIND_VALUE
    runs = client.search_runs([exp.experiment_id], max_results=100)
    cells = {r.info.run_id: r for r in runs if r.data.tags.get("vip.pilot") == "human_good"}
    assert {r.info.run_name for r in cells.values()} == {f"human_good/{a}" for a in ASSISTANTS}
    # the order the link asks for: crash difference, lowest first; the solo cell (no difference) last
    expected = sorted(cells, key=lambda i: (math.isnan(d := cells[i].data.metrics.get("diff_crashes", math.nan)),
                                            0.0 if math.isnan(d) else d))
    assert any(r.data.tags.get("vip.kind") == "sweep" for r in runs)  # in the experiment, not in the table

    rows = []
    for budget in (20_000, 40_000, 80_000):  # a loaded machine may need more time for the table to fill
        rows = table_rows(render(url, tmp_path / f"chromium-{budget}", budget), exp.experiment_id)
        if len(rows) >= len(cells) and all(r["name"] for r in rows):
            break
    assert [r["run_id"] for r in rows] == expected, rows
    assert [r["name"] for r in rows] == [cells[i].info.run_name for i in expected]
    # the view's columns: each cell's crash difference (none for the solo cell) and its rule
    for r in rows:
        diff = cells[r["run_id"]].data.metrics.get("diff_crashes")
        shown = r["cells"].get("metrics.`diff_crashes`")
        assert shown == "-" if diff is None else float(shown) == diff, r
        assert r["cells"].get("tags.`vip.rule`") == cells[r["run_id"]].data.tags["vip.rule"], r
