"""A shared MLflow tracking server on this machine: PostgreSQL backend, artifacts on disk.

    python -m vip.server start [--root outputs] [--port 5000]   # prints the tracking URI
    python -m vip.server status
    python -m vip.server stop

`start` initialises a PostgreSQL cluster in `<root>/postgres/` (once; later starts reuse it),
starts it on 127.0.0.1 on a free port (TCP only, password authentication), creates the `mlflow`
database, then starts `mlflow server` in light mode (one web worker, no job runners) on
127.0.0.1 with that database as its backend store and `<root>/server-artifacts/` as the
artifact destination. Artifacts are proxied: clients upload and download them over HTTP
(`mlflow-artifacts:/...`), so jobs on other machines need no shared filesystem. `start` returns
once the server answers `/health`; the state (ports, process ids, URI) is kept in
`<root>/tracking-server.json` for `status` and `stop`.

PostgreSQL refuses to run as root: when started as root, the cluster is owned by and run as the
`postgres` system user (created by Debian's `postgresql` package), through `runuser`.

Point runs at the server with `tracking=server` (the URI comes from `VIP_TRACKING_URI`, default
http://127.0.0.1:5000). MLflow's PostgreSQL backend needs `psycopg2-binary`.
"""
from __future__ import annotations

import argparse
import glob
import json
import os
import pwd
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from dataclasses import asdict, dataclass
from pathlib import Path

STATE_FILE = "tracking-server.json"
DB_NAME = "mlflow"
DB_USER = "vip"
RUN_AS_ROOT_USER = "postgres"


class ServerError(RuntimeError):
    """A step of starting or stopping the server failed; the message says which and why."""


@dataclass
class ServerState:
    root: str
    pg_data: str
    pg_port: int
    pg_user: str          # the OS user running PostgreSQL
    mlflow_port: int
    mlflow_pid: int
    uri: str
    artifacts: str
    startup_s: dict

    @property
    def backend_uri(self) -> str:
        return backend_uri(Path(self.root), self.pg_port)


# --------------------------------------------------------------------------------------------
# PostgreSQL


def pg_bindir() -> Path | None:
    """Directory holding initdb/pg_ctl: on PATH, else Debian's /usr/lib/postgresql/<version>/bin."""
    found = shutil.which("pg_ctl")
    if found and shutil.which("initdb"):
        return Path(os.path.realpath(found)).parent
    candidates = sorted(glob.glob("/usr/lib/postgresql/*/bin/pg_ctl"),
                        key=lambda p: int(p.split("/")[-3]) if p.split("/")[-3].isdigit() else 0)
    return Path(candidates[-1]).parent if candidates else None


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _os_user() -> str:
    """The OS user that owns and runs the cluster: ourselves, or `postgres` if we are root."""
    if os.geteuid() != 0:
        return pwd.getpwuid(os.geteuid()).pw_name
    try:
        pwd.getpwnam(RUN_AS_ROOT_USER)
    except KeyError:
        raise ServerError(f"running as root, but there is no '{RUN_AS_ROOT_USER}' user to run PostgreSQL "
                          "(install Debian's postgresql package, or run as an ordinary user)") from None
    return RUN_AS_ROOT_USER


def _as_user(user: str, cmd: list[str]) -> list[str]:
    if os.geteuid() == 0 and user != "root":
        return ["runuser", "-u", user, "--", *cmd]
    return cmd


def _run(cmd: list[str], what: str, env: dict | None = None, timeout: float = 120) -> str:
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout)
    if r.returncode != 0:
        raise ServerError(f"{what} failed (exit {r.returncode}): {(r.stderr or r.stdout).strip()[-1500:]}")
    return r.stdout


def _password_file(root: Path) -> Path:
    return root / "postgres" / "password"


def backend_uri(root: Path, port: int) -> str:
    password = _password_file(root).read_text().strip()
    return f"postgresql+psycopg2://{DB_USER}:{password}@127.0.0.1:{port}/{DB_NAME}"


def _check_traversable(path: Path, user: str) -> None:
    """PostgreSQL run as `user` must be able to reach its data directory."""
    if os.geteuid() != 0 or user == "root":
        return
    r = subprocess.run(_as_user(user, ["test", "-x", str(path)]), capture_output=True)
    if r.returncode != 0:
        raise ServerError(f"the '{user}' user cannot reach {path} (a parent directory is not "
                          "world-executable); put the root directory elsewhere or chmod o+x its parents")


def init_cluster(root: Path) -> tuple[Path, str]:
    """Initialise `<root>/postgres/data` once (superuser `vip`, scram password). Returns (data, os user)."""
    bindir = pg_bindir()
    if bindir is None:
        raise ServerError("PostgreSQL is not installed (no initdb/pg_ctl; Debian: apt-get install -y postgresql)")
    user = _os_user()
    pg_root = root / "postgres"
    data = pg_root / "data"
    pg_root.mkdir(parents=True, exist_ok=True)
    if os.geteuid() == 0 and user != "root":
        shutil.chown(pg_root, user)
    _check_traversable(pg_root, user)
    pw = _password_file(root)
    if not pw.exists():
        pw.write_text(secrets.token_hex(16) + "\n")
    pw.chmod(0o600)  # readable by the owner (us) only; initdb reads a copy below
    if (data / "PG_VERSION").exists():
        return data, user
    pwcopy = pg_root / ".initdb-password"
    pwcopy.write_text(pw.read_text())
    pwcopy.chmod(0o600)
    if os.geteuid() == 0 and user != "root":
        shutil.chown(pwcopy, user)
    try:
        _run(_as_user(user, [str(bindir / "initdb"), "-D", str(data), "-U", DB_USER, "-E", "UTF8",
                             "--locale=C", "--auth=scram-sha-256", f"--pwfile={pwcopy}"]), "initdb")
    finally:
        pwcopy.unlink(missing_ok=True)
    return data, user


def start_postgres(root: Path, port: int | None = None) -> tuple[Path, str, int]:
    data, user = init_cluster(root)
    port = port or free_port()
    log = root / "postgres" / "server.log"
    opts = f"-c listen_addresses=127.0.0.1 -p {port} -c unix_socket_directories=''"
    _run(_as_user(user, [str(pg_bindir() / "pg_ctl"), "-D", str(data), "-l", str(log), "-o", opts,
                         "-w", "-t", "60", "start"]), f"starting PostgreSQL (log: {log})")
    env = {**os.environ, "PGPASSWORD": _password_file(root).read_text().strip()}
    out = _run([str(pg_bindir() / "psql"), "-h", "127.0.0.1", "-p", str(port), "-U", DB_USER, "-d", "postgres",
                "-tAc", f"SELECT 1 FROM pg_database WHERE datname = '{DB_NAME}'"], "checking the database", env)
    if out.strip() != "1":
        _run([str(pg_bindir() / "createdb"), "-h", "127.0.0.1", "-p", str(port), "-U", DB_USER, DB_NAME],
             "createdb", env)
    return data, user, port


def stop_postgres(data: Path, user: str) -> None:
    bindir = pg_bindir()
    if bindir is None or not (data / "postmaster.pid").exists():
        return
    subprocess.run(_as_user(user, [str(bindir / "pg_ctl"), "-D", str(data), "-m", "fast", "-w", "stop"]),
                   capture_output=True, timeout=60)


# --------------------------------------------------------------------------------------------
# MLflow server


def wait_healthy(uri: str, timeout: float, proc: subprocess.Popen | None = None, log: Path | None = None) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc is not None and proc.poll() is not None:
            tail = log.read_text()[-2000:] if log and log.exists() else ""
            raise ServerError(f"mlflow server exited with code {proc.returncode}:\n{tail}")
        try:
            with urllib.request.urlopen(f"{uri}/health", timeout=2) as r:
                if r.status == 200:
                    return
        except OSError:
            pass
        time.sleep(0.25)
    raise ServerError(f"mlflow server did not answer {uri}/health within {timeout:.0f} s (log: {log})")


def start(root: str | Path = "outputs", port: int = 5000, timeout: float = 180) -> ServerState:
    """Start PostgreSQL and the MLflow server (port 0: a free port); returns their state."""
    root = Path(root).resolve()
    root.mkdir(parents=True, exist_ok=True)
    existing = read_state(root)
    if existing is not None and _alive(existing.mlflow_pid):
        raise ServerError(f"a tracking server from {root} is already running at {existing.uri} "
                          "(python -m vip.server stop)")
    port = port or free_port()
    with socket.socket() as s:
        if s.connect_ex(("127.0.0.1", port)) == 0:
            raise ServerError(f"port {port} on 127.0.0.1 is taken (choose another with --port, or 0 for any)")
    t0 = time.perf_counter()
    data, user, pg_port = start_postgres(root)
    t1 = time.perf_counter()
    artifacts = root / "server-artifacts"
    artifacts.mkdir(parents=True, exist_ok=True)
    log = root / "mlflow-server.log"
    env = {**os.environ,
           "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false",  # no job-runner processes (~3 GB less)
           "MLFLOW_DISABLE_TELEMETRY": "true",
           "MLFLOW_BACKEND_STORE_URI": backend_uri(root, pg_port)}  # not on the command line: it has the password
    mlflow_exe = Path(sys.executable).with_name("mlflow")
    cmd = [str(mlflow_exe) if mlflow_exe.exists() else "mlflow", "server",
           "--host", "127.0.0.1", "--port", str(port), "--workers", "1",
           "--artifacts-destination", artifacts.as_uri()]
    with open(log, "ab") as fh:
        proc = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT, env=env, cwd=root,
                                start_new_session=True)
    uri = f"http://127.0.0.1:{port}"
    state = ServerState(root=str(root), pg_data=str(data), pg_port=pg_port, pg_user=user, mlflow_port=port,
                        mlflow_pid=proc.pid, uri=uri, artifacts=str(artifacts), startup_s={})
    write_state(state)
    try:
        wait_healthy(uri, timeout, proc, log)
    except BaseException:
        stop(root)
        raise
    t2 = time.perf_counter()
    state.startup_s = {"postgres": round(t1 - t0, 2), "mlflow": round(t2 - t1, 2), "total": round(t2 - t0, 2)}
    write_state(state)
    return state


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
        return True
    except (ProcessLookupError, PermissionError):
        return False


def read_state(root: str | Path) -> ServerState | None:
    path = Path(root).resolve() / STATE_FILE
    if not path.exists():
        return None
    return ServerState(**json.loads(path.read_text()))


def write_state(state: ServerState) -> None:
    (Path(state.root) / STATE_FILE).write_text(json.dumps(asdict(state), indent=2) + "\n")


def stop(root: str | Path = "outputs", timeout: float = 20) -> bool:
    """Stop the MLflow server (its whole process group) and PostgreSQL. False if nothing was running."""
    root = Path(root).resolve()
    state = read_state(root)
    if state is None:
        data = root / "postgres" / "data"
        if (data / "postmaster.pid").exists():
            stop_postgres(data, _os_user())
            return True
        return False
    if _alive(state.mlflow_pid):
        try:
            os.killpg(state.mlflow_pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
        deadline = time.monotonic() + timeout
        while _alive(state.mlflow_pid) and time.monotonic() < deadline:
            try:  # reap it if it is our own child
                os.waitpid(state.mlflow_pid, os.WNOHANG)
            except ChildProcessError:
                pass
            time.sleep(0.1)
        if _alive(state.mlflow_pid):
            try:
                os.killpg(state.mlflow_pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
    stop_postgres(Path(state.pg_data), state.pg_user)
    (root / STATE_FILE).unlink(missing_ok=True)
    return True


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m vip.server", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("start", help="start PostgreSQL + mlflow server; prints the tracking URI")
    s.add_argument("--root", default="outputs", help="folder for the cluster, artifacts, logs (default outputs)")
    s.add_argument("--port", type=int, default=5000, help="MLflow port on 127.0.0.1 (0: any free port)")
    for name in ("stop", "status"):
        sub.add_parser(name).add_argument("--root", default="outputs")
    a = p.parse_args(argv)
    try:
        if a.cmd == "start":
            try:
                Path(a.root).mkdir(parents=True, exist_ok=True)
            except OSError as e:  # before PostgreSQL starts: nothing to stop
                print(f"vip.server: error: --root {a.root!r} is invalid: {e.strerror}: {e.filename}", file=sys.stderr)
                return 2
            st = start(a.root, a.port)
            print(f"MLflow tracking server: {st.uri}  (PostgreSQL on 127.0.0.1:{st.pg_port}, artifacts in "
                  f"{st.artifacts}; started in {st.startup_s['total']:.1f} s: PostgreSQL "
                  f"{st.startup_s['postgres']:.1f} s, MLflow {st.startup_s['mlflow']:.1f} s)")
            print(f"  export VIP_TRACKING_URI={st.uri}   # then: python -m vip.run ... tracking=server")
            print(f"  stop it with: python -m vip.server stop --root {a.root}")
        elif a.cmd == "status":
            st = read_state(a.root)
            if st is None or not _alive(st.mlflow_pid):
                print("no tracking server running")
                return 1
            print(st.uri)
        else:
            print("stopped" if stop(a.root) else "no tracking server running")
    except ServerError as e:
        print(f"vip.server: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
