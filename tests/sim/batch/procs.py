"""Process-table helpers for the tests that kill runs: who is still alive, read from /proc."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path


def _stat(pid: str) -> tuple[str, int, int] | None:
    """(state, ppid, pgrp) of a process, or None once it is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text[text.rindex(")") + 2 :].split()  # after "pid (comm) "
    return fields[0], int(fields[1]), int(fields[2])


def _live(field: int, value: int) -> list[int]:
    """Live (not zombie) processes whose stat `field` (1: ppid, 2: pgrp) is `value`."""
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            st = _stat(entry)
            if st is not None and st[field] == value and st[0] != "Z":
                out.append(int(entry))
    return out


def group_members(pgid: int) -> list[int]:
    """Live (not zombie) processes of process group `pgid`."""
    return _live(2, pgid)


def children_of(pid: int) -> list[int]:
    """Live child processes of `pid`."""
    return _live(1, pid)


def wait_gone(pgid: int, timeout_s: float = 10.0) -> list[int]:
    """Wait until group `pgid` has no live member; returns those still alive at the timeout."""
    deadline = time.monotonic() + timeout_s
    while True:
        alive = group_members(pgid)
        if not alive or time.monotonic() >= deadline:
            return alive
        time.sleep(0.05)


def kill_after_rows(cmd: list[str], cwd: Path, out: Path, rows: int, timeout_s: float, poll_s: float
                    ) -> tuple[subprocess.Popen, list[int], list[int]]:
    """Start `cmd` in a session of its own (PYTHONPATH `cwd`), SIGKILL it once `out` holds `rows`
    rows (or after `timeout_s`), and wait for its group to go: (the process, the group's members just
    before the kill, those still alive 10 s after)."""
    from sim.batch.results_file import read_rows

    env = {**os.environ, "PYTHONPATH": str(cwd)}
    proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and len(read_rows(out)) < rows:
            time.sleep(poll_s)
        members = group_members(proc.pid)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        left = wait_gone(proc.pid, timeout_s=10)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # only if the caller's assertion is about to fail
        except ProcessLookupError:
            pass
    return proc, members, left


def cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""
