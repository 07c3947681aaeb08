"""The meshcat server of `swmr view` dies with its parent: no orphan after SIGKILL or SIGTERM."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # the whole file: browser or subprocess tests (pytest -m 'not slow' skips it)

try:
    import psutil
except ImportError:  # read /proc instead (Linux)
    psutil = None
    if not Path("/proc/self/stat").exists():
        pytest.skip("needs psutil or /proc", allow_module_level=True)

GONE_WITHIN = 2.0  # [s] the bound for the server to be gone after its parent died
START_TIMEOUT = 120.0  # [s] generous: swmr view imports Pinocchio and meshcat on a shared 2-core machine


def _swmr() -> list[str]:
    script = Path(sys.executable).with_name("swmr")  # the console script pip installed
    return [str(script)] if script.exists() else [sys.executable, "-m", "swmr"]


@pytest.fixture(scope="module")
def result_dir(tmp_path_factory, paper_robot):
    """A tiny saved result (0.1 s of the paper manoeuvre), written through the public API."""
    from swmr.maneuver import Scenario
    from swmr.simulate import simulate

    return simulate(Scenario.paper(), duration=0.1, robot=paper_robot).save(tmp_path_factory.mktemp("res") / "paper")


def _alive(pid: int) -> bool:
    """True while ``pid`` runs (a zombie waiting for its new parent to reap it has ended)."""
    if psutil is None:
        try:
            return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
        except (OSError, IndexError):
            return False
    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def _server_children(pid: int) -> list[int]:
    """Pids of the meshcat servers among the descendants of ``pid``."""
    if psutil is not None:
        return [c.pid for c in psutil.Process(pid).children(recursive=True)
                if "ZMQWebSocketBridge" in " ".join(c.cmdline())]
    parents = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                parents[int(d.name)] = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                pass
    family, grew = {pid}, True
    while grew:
        more = {c for c, p in parents.items() if p in family} - family
        family |= more
        grew = bool(more)
    out = []
    for c in family - {pid}:
        try:
            if b"ZMQWebSocketBridge" in Path(f"/proc/{c}/cmdline").read_bytes():
                out.append(c)
        except OSError:
            pass
    return out


def _listening_pids(port: int) -> set[int]:
    """Pids with a LISTEN socket on ``port`` (empty without psutil: the process check then suffices)."""
    if psutil is None:
        return set()
    return {c.pid for c in psutil.net_connections("tcp") if c.status == psutil.CONN_LISTEN and c.laddr.port == port}


def _listening_ports() -> set[int]:
    ports = set()
    for name in ("/proc/net/tcp", "/proc/net/tcp6"):
        if Path(name).exists():
            for line in Path(name).read_text().splitlines()[1:]:
                fields = line.split()
                if fields[3] == "0A":  # LISTEN
                    ports.add(int(fields[1].rsplit(":", 1)[1], 16))
    return ports


def _wait_for_line(proc: subprocess.Popen, prefix: str, timeout: float) -> str:
    """The first stdout line of ``proc`` that starts with ``prefix`` (the rest is drained in a thread)."""
    found: list[str] = []
    seen: list[str] = []
    ready = threading.Event()

    def drain():
        for line in proc.stdout:
            seen.append(line)
            if not found and line.startswith(prefix):
                found.append(line)
                ready.set()

    threading.Thread(target=drain, daemon=True).start()
    if not ready.wait(timeout):
        proc.kill()
        raise AssertionError(f"no {prefix!r} line within {timeout} s; stdout: {seen[-20:]}; "
                             f"stderr: {proc.stderr.read()[-2000:]}")
    return found[0]


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_view_server_dies_with_swmr_view(result_dir, tmp_path, sig):
    """`swmr view RESULT --no-wait` (live) killed by ``sig``: within 2 s no process of its meshcat
    server is left, and none of its sockets listens."""
    proc = subprocess.Popen(_swmr() + ["view", str(result_dir), "--no-wait"], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    servers: list[int] = []
    try:
        line = _wait_for_line(proc, "meshcat viewer: http://127.0.0.1:", START_TIMEOUT)
        port = int(line.split("http://127.0.0.1:")[1].split("/")[0])
        assert port in _listening_ports()
        servers = _server_children(proc.pid)  # recorded before the kill
        assert servers
        os.kill(proc.pid, sig)
        proc.wait(timeout=10)
        deadline = time.monotonic() + GONE_WITHIN
        while time.monotonic() < deadline and any(_alive(p) for p in servers):
            time.sleep(0.05)
        assert not [p for p in servers if _alive(p)], "meshcat server left running"
        # the port may be taken again at once by another meshcat (of another test): only the server's
        # own sockets must be gone
        assert not _listening_pids(port) & set(servers)
    finally:
        if proc.poll() is None:
            proc.kill()
        for pid in servers:  # nothing of ours left behind, whatever failed
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)


def test_server_exits_when_its_stdin_closes():
    """The portable fallback alone: closing the pipe to the server's stdin ends the server within 2 s
    (without terminate or kill)."""
    from swmr.viz.server import MeshcatServer

    server = MeshcatServer()
    try:
        server._proc.stdin.close()
        deadline = time.monotonic() + GONE_WITHIN
        while time.monotonic() < deadline and server.running:
            time.sleep(0.05)
        assert not server.running
    finally:
        server.close()


_PARENT = textwrap.dedent("""
    import os, subprocess, sys, time
    from swmr.viz.server import MeshcatServer
    server = MeshcatServer()
    fd = server._proc.stdin.fileno()
    os.set_inheritable(fd, True)
    # a second holder of the pipe's write end: the server's stdin never reaches EOF
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"], pass_fds=[fd],
                              start_new_session=True)
    print(server.pid, holder.pid, flush=True)
    time.sleep(60)
""")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_server_dies_with_its_parent_even_when_its_stdin_stays_open():
    """Linux: PR_SET_PDEATHSIG alone ends the server when its parent is SIGKILLed, even when
    another process still holds its stdin pipe open (so the EOF fallback cannot fire)."""
    parent = subprocess.Popen([sys.executable, "-c", _PARENT], stdout=subprocess.PIPE, text=True)
    server_pid = holder_pid = None
    try:
        server_pid, holder_pid = (int(x) for x in parent.stdout.readline().split())
        assert _alive(server_pid)
        parent.kill()
        parent.wait()
        deadline = time.monotonic() + GONE_WITHIN
        while time.monotonic() < deadline and _alive(server_pid):
            time.sleep(0.05)
        assert not _alive(server_pid)
    finally:
        if parent.poll() is None:
            parent.kill()
        for pid in (server_pid, holder_pid):
            if pid is not None and _alive(pid):
                os.kill(pid, signal.SIGKILL)
