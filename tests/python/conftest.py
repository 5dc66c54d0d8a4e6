"""Fixtures: a real dfm-server process on a loopback port, and clients of it.

The server binary is $DFM_SERVER, else build/server/tools/dfm-server of this repository.
It is started with ``--listen 127.0.0.1:0 --backend auto --no-state`` (no test keeps
state) and prints ``dfm-server: listening on 127.0.0.1:PORT`` once it serves. When a test fails, the tail
of every running server's stderr is attached to the report.
"""

import os
import queue
import re
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "python_client"))

import dfm  # noqa: E402

DATA = Path(__file__).resolve().parent / "data"
EMPTY_SCENE = DATA / "empty_scene.json"
STARTUP_TIMEOUT_S = 60.0
_LISTENING = re.compile(r"dfm-server: listening on (\S+):(\d+)")

# A camera looking at the origin from +z: a unit sphere at the origin covers the middle
# ~40% of the image height.
CAMERA = dfm.Camera(eye=(0, 0, 6), target=(0, 0, 0), fov_y=45)

_running = []


def eventually(predicate, timeout: float = 30.0, interval: float = 0.02):
    """Calls ``predicate`` until it returns something true or ``timeout`` seconds pass,
    and returns its last result. For server state that no stream reports (the stream and
    subscriber counts of GetServerInfo, which change when the server's reactor finishes):
    every round reads the state itself, and the timeout is a deadline for a hung server,
    never a duration the test relies on."""
    deadline = time.monotonic() + timeout
    while True:
        result = predicate()
        if result or time.monotonic() >= deadline:
            return result
        time.sleep(interval)


def server_binary() -> Path:
    env = os.environ.get("DFM_SERVER")
    return Path(env) if env else REPO / "build" / "server" / "tools" / "dfm-server"


class ServerProcess:
    """One dfm-server process; ``address`` is "127.0.0.1:PORT"."""

    def __init__(self, *args: str):
        binary = server_binary()
        if not binary.is_file():
            pytest.fail(f"dfm-server not found at {binary} (build the project or set "
                        "DFM_SERVER)", pytrace=False)
        # --no-state: a test never keeps (or finds) a scene in the per-user state directory.
        self.args = [str(binary), "--listen", "127.0.0.1:0", "--backend", "auto", "--no-state",
                     *args]
        self._stderr = tempfile.TemporaryFile(mode="w+b")
        env = dict(os.environ)
        env.pop("DFM_TOKEN", None)  # the server reads its token from there too
        self.proc = subprocess.Popen(self.args, stdout=subprocess.PIPE, stderr=self._stderr,
                                     stdin=subprocess.DEVNULL, env=env)
        self._lines: "queue.Queue" = queue.Queue()
        self.stdout_lines = []
        threading.Thread(target=self._drain, daemon=True).start()
        self.address = self._wait_listening()
        _running.append(self)

    def _drain(self) -> None:
        for raw in self.proc.stdout:
            line = raw.decode("utf-8", "replace").rstrip("\n")
            self.stdout_lines.append(line)
            self._lines.put(line)
        self._lines.put(None)

    def _wait_listening(self) -> str:
        deadline = time.monotonic() + STARTUP_TIMEOUT_S
        while True:
            left = deadline - time.monotonic()
            line = ""
            if left > 0:
                try:
                    line = self._lines.get(timeout=left)
                except queue.Empty:
                    continue
            if left <= 0 or line is None:
                self.stop()
                why = "exited" if line is None else (
                    f"did not report 'listening' within {STARTUP_TIMEOUT_S:.0f} s")
                pytest.fail(f"dfm-server {why} ({' '.join(self.args)}); exit code "
                            f"{self.proc.returncode}\nstdout:\n" + "\n".join(self.stdout_lines)
                            + "\nstderr:\n" + self.stderr_text(), pytrace=False)
            m = _LISTENING.search(line)
            if m:
                return f"{m.group(1)}:{m.group(2)}"

    def stderr_text(self, limit: int = 6000) -> str:
        self._stderr.flush()
        self._stderr.seek(0)
        text = self._stderr.read().decode("utf-8", "replace")
        return text[-limit:]

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self) -> None:
        if self in _running:
            _running.remove(self)
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    if call.excinfo is not None and not call.excinfo.errisinstance(pytest.skip.Exception):
        for server in list(_running):
            state = "running" if server.alive() else f"exited ({server.proc.returncode})"
            item.add_report_section(call.when, f"dfm-server {server.address} stderr, {state}",
                                    server.stderr_text())
    yield


@pytest.fixture(scope="module")
def server():
    """A server shared by one test module, started on the minimal scene (two lights)."""
    s = ServerProcess("--scene", str(EMPTY_SCENE))
    yield s
    s.stop()


@pytest.fixture
def fresh_server():
    """A server of its own for one test (empty history), on the minimal scene."""
    s = ServerProcess("--scene", str(EMPTY_SCENE))
    yield s
    s.stop()


@pytest.fixture
def client(server):
    """A client of the module's server, its scene reset to the minimal scene."""
    assert server.alive(), "dfm-server exited:\n" + server.stderr_text()
    with dfm.connect(server.address, timeout=30) as c:
        c.load(EMPTY_SCENE)
        yield c


@pytest.fixture
def fresh_client(fresh_server):
    with dfm.connect(fresh_server.address, timeout=30) as c:
        yield c
