"""A two-node Ray cluster emulated on one machine, for the Ray executor's tests.

- head: `ray start --head --num-cpus=0` from the project's venv (the driver's machine); it runs
  no task;
- worker node: `ray start --address=...` with 2 CPUs from a *bare* venv (Ray + virtualenv and
  nothing of ours), inside a mount namespace (`unshare -m`) where the repository, the project's
  venv and pytest's temp folder are hidden under empty directories: a second machine that has
  never seen the project.

Every process is started here in its own session and stopped by its process group.
"""

from __future__ import annotations

import contextlib
import os
import shlex
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path

WORKER_IP = "127.0.0.2"  # loopback alias: the worker node's own address, distinct from the head's


def mount_namespace_problem(scratch: Path) -> str | None:
    """Why this machine cannot hide a folder in a mount namespace, or None if it can."""
    a, b = scratch / "ns-a", scratch / "ns-b"
    a.mkdir(parents=True, exist_ok=True)
    b.mkdir(parents=True, exist_ok=True)
    script = f"mount --make-rprivate / && mount --bind {shlex.quote(str(a))} {shlex.quote(str(b))}"
    try:
        res = subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True, text=True,
                             timeout=30)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"cannot run unshare -m: {exc}"
    if res.returncode != 0:
        return f"cannot make a mount namespace (unshare -m + mount --bind): {res.stderr.strip()}"
    return None


def build_bare_venv(dest: Path) -> tuple[Path, float]:
    """A venv with only the driver's Ray version and virtualenv; returns (python, seconds)."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "venv", str(dest)], check=True, capture_output=True)
    python = dest / "bin" / "python"
    res = subprocess.run(
        [str(python), "-m", "pip", "install", "-q", "--disable-pip-version-check",
         f"ray=={metadata.version('ray')}", "virtualenv"],
        capture_output=True, text=True,
    )
    if res.returncode != 0:
        raise RuntimeError(f"pip install ray into {dest} failed: {res.stderr.strip()[-2000:]}")
    return python, time.perf_counter() - t0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for(path: Path, text: str, proc: subprocess.Popen, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if path.exists() and text in path.read_text(errors="replace"):
            return
        if proc.poll() is not None:
            break
        time.sleep(0.2)
    tail = path.read_text(errors="replace")[-3000:] if path.exists() else ""
    raise RuntimeError(f"{path.name}: no {text!r} within {timeout_s:.0f} s:\n{tail}")


def _stop(proc: subprocess.Popen) -> None:
    """SIGTERM the session we started (`ray start --block` stops its children); KILL what is left."""
    sid = proc.pid
    for pid in session_processes(sid):
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGTERM)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and session_processes(sid):
        proc.poll()
        time.sleep(0.2)
    for pid in session_processes(sid):
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)
    proc.wait(timeout=30)


def _processes():
    """Every live (non-zombie) process: its pid, its /proc stat fields after the name (state,
    parent, group, session, ...) and its command line."""
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
            cmd = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split()
        if fields[0] != "Z":
            yield int(d.name), fields, cmd


def session_processes(sid: int, prefix: str = "") -> list[int]:
    """Live (non-zombie) processes of session `sid` whose command line starts with `prefix`."""
    return [pid for pid, fields, cmd in _processes() if int(fields[3]) == sid and cmd.startswith(prefix)]


@dataclass
class EmulatedCluster:
    """Head (0 CPUs) + one bare worker node (2 CPUs) that cannot see `hidden` folders."""

    scratch: Path
    bare_python: Path
    hidden: list[Path]
    address: str = ""
    worker_cpus: int = 2
    start_s: float = 0.0
    procs: list[subprocess.Popen] = field(default_factory=list)

    @property
    def worker_session(self) -> int:
        return self.procs[1].pid

    def start(self) -> None:
        t0 = time.perf_counter()
        empty = self.scratch / "empty"
        empty.mkdir(parents=True, exist_ok=True)
        temp = self.scratch / "ray"
        port = free_port()
        self.address = f"127.0.0.1:{port}"
        env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_") and k != "PYTHONPATH"}
        ray_bin = str(Path(sys.executable).with_name("ray"))
        head_log = self.scratch / "head.log"
        self._spawn([ray_bin, "start", "--head", "--block", "--num-cpus=0", f"--port={port}",
                     "--node-ip-address=127.0.0.1", f"--temp-dir={temp}", "--include-dashboard=false",
                     f"--dashboard-agent-listen-port={free_port()}", "--disable-usage-stats"],
                    head_log, env)
        _wait_for(head_log, "Ray runtime started", self.procs[0], 120)
        mounts = " && ".join(
            f"mount --bind {shlex.quote(str(empty))} {shlex.quote(str(h))}" for h in self.hidden
        )
        bare_ray = shlex.quote(str(self.bare_python.with_name("ray")))
        script = (
            f"mount --make-rprivate / && {mounts} && cd / && exec {bare_ray} start --block "
            f"--address={self.address} --num-cpus={self.worker_cpus} --node-ip-address={WORKER_IP} "
            f"--dashboard-agent-listen-port={free_port()} --disable-usage-stats"
        )
        worker_log = self.scratch / "worker.log"
        self._spawn(["unshare", "-m", "sh", "-c", script], worker_log, env)
        _wait_for(worker_log, "Ray runtime started", self.procs[1], 120)
        self.start_s = time.perf_counter() - t0

    def _spawn(self, argv: list[str], log: Path, env: dict) -> None:
        with log.open("w") as fh:  # the child keeps its own copy of the descriptor
            self.procs.append(subprocess.Popen(argv, stdout=fh, stderr=subprocess.STDOUT, env=env,
                                               start_new_session=True))

    def stop(self) -> None:
        for proc in reversed(self.procs):
            _stop(proc)
        self.procs.clear()


def descendants(pid: int, prefix: str = "") -> list[int]:
    """Live processes below `pid` whose command line starts with `prefix`."""
    parent, cmds = {}, {}
    for p, fields, cmd in _processes():
        parent[p], cmds[p] = int(fields[1]), cmd
    out = []
    for p in parent:
        q = p
        while q in parent and q != pid:
            q = parent[q]
        if q == pid and p != pid and cmds[p].startswith(prefix):
            out.append(p)
    return out
