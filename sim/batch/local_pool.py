"""A small process pool for the experiment runner: workers that start (and warm up) once, take
tasks in chunks, send every result back the moment it is ready, and die with their parent.

Why not `concurrent.futures`: its spawned workers each repeat the imports and the numba
compilation of the parent (~2 s, more than many batches' useful work), and after a SIGKILL of
the parent its workers and the multiprocessing resource tracker live on. Here:

- start "fork" (the default on Linux): the parent runs the initializer itself (imports, kernel
  warm-up), then forks the workers, which inherit everything: nothing is imported or compiled
  twice. Forking needs a parent that is safe to fork (`_fork_unsafe`); otherwise, and on other
  systems, "spawn" is used.
- start "spawn": each worker is a fresh `python -m sim.batch.local_pool` that runs the initializer
  itself before its first task.
- No multiprocessing module at all, so no resource tracker. Each worker has two pipes (tasks
  in, results out) carrying length-prefixed pickles:

      parent -> worker   ("init", target, initializer | None, init_arg), then ("run", chunk)...;
                         end of file = stop
      worker -> parent   ("done", index, result) per item, or ("failed", index, text) and exit;
                         at end of file ("stats", -1, {cpu, init and run seconds}) and exit

- A worker dies with its parent: prctl(PR_SET_PDEATHSIG, SIGKILL) on Linux (checked against the
  parent's pid right after, for a parent that died first), a watchdog thread polling getppid()
  elsewhere; and it stops at end of file on its task pipe. Workers ignore SIGINT (the parent
  stops them), and their stdout goes to stderr, since the parent's stdout may carry JSON.

Items are handed out in order, in chunks of at most `chunksize` (smaller towards the end),
each worker holding at most `depth` chunks; results come back in completion order.

Every call leaves a `PoolStats` (`last_stats()`): per worker its start, first and last result,
items and CPU seconds (its own `time.process_time`, split into the initializer and the items), and the
parent's time blocked waiting for results, the time its consumer held the generator (e.g.
writing rows) and its CPU seconds. `scripts/bench_experiment.py --profile` reads it to show
what bounds a batch's speed-up.
"""

from __future__ import annotations

import logging
import os
import pickle
import selectors
import signal
import struct
import subprocess
import sys
import threading
import time
import traceback
import warnings
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

log = logging.getLogger("sim.local_pool")

_HEADER = struct.Struct(">Q")
PR_SET_PDEATHSIG = 1
STOP_GRACE_S = 5.0  # how long a stopping worker may take before it is killed


class WorkerError(RuntimeError):
    """A task raised in a worker, or a worker died."""


# Modules that start runtime threads of their own on import (rerun: a tokio runtime and a
# jemalloc thread), which a forked child would inherit broken.
_FORK_UNSAFE_MODULES = ("rerun_bindings",)


def start_method(requested: str = "auto") -> str:
    """"fork" or "spawn" for `requested` ("auto": fork on Linux when forking is safe here)."""
    if requested not in ("auto", "fork", "spawn"):
        raise ValueError(f"start method must be auto, fork or spawn, got {requested!r}")
    if requested == "spawn":
        return "spawn"
    why = _fork_unsafe()
    if why and requested == "fork":
        log.info("starting workers with spawn, not fork: %s", why)
    return "spawn" if why else "fork"


def _fork_unsafe() -> str:
    """Why forking this process now would be unsafe ('' when it is safe).

    Safe means Linux, no Python thread besides this one, none of `_FORK_UNSAFE_MODULES`
    loaded and no Ray running here. The idle thread pools OpenBLAS starts when numpy and
    scipy load are not counted: OpenBLAS re-initialises them in a forked child
    (pthread_atfork), which is how every fork-based pool of numpy code (multiprocessing's
    default on Linux) works.
    """
    if not sys.platform.startswith("linux") or not hasattr(os, "fork"):
        return f"fork is not used on {sys.platform}"
    if threading.active_count() > 1:
        return f"{threading.active_count() - 1} Python thread(s) besides the main one"
    loaded = [m for m in _FORK_UNSAFE_MODULES if m in sys.modules]
    if loaded:
        return f"{', '.join(loaded)} already imported"
    ray = sys.modules.get("ray")
    if ray is not None and getattr(ray, "is_initialized", lambda: False)():
        return "Ray is running in this process"  # its core worker threads
    return ""


# ---------------------------------------------------------------------------------- wire format


def _send(fd: int, message) -> None:
    data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    view = memoryview(_HEADER.pack(len(data)) + data)
    while view:
        view = view[os.write(fd, view) :]


def _read_exact(fd: int, n: int) -> bytes | None:
    parts, got = [], 0
    while got < n:
        chunk = os.read(fd, n - got)
        if not chunk:
            return None
        parts.append(chunk)
        got += len(chunk)
    return b"".join(parts)


def _recv(fd: int):
    """The next message on a blocking pipe, or None at end of file."""
    head = _read_exact(fd, _HEADER.size)
    if head is None:
        return None
    body = _read_exact(fd, _HEADER.unpack(head)[0])
    return None if body is None else pickle.loads(body)


# --------------------------------------------------------------------------------- worker side


def die_with_parent(parent_pid: int) -> None:
    """Make this process exit when `parent_pid` (its parent) dies."""
    armed = False
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            armed = libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0
        except (OSError, AttributeError):
            armed = False
    if os.getppid() != parent_pid:  # the parent died before the signal was armed
        os._exit(1)
    if not armed:
        threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()


def _watch_parent(parent_pid: int) -> None:
    while True:
        time.sleep(0.5)
        if os.getppid() != parent_pid:
            os._exit(1)


def serve(task_fd: int, result_fd: int, parent_pid: int) -> int:
    """A worker's life: set up, then run items until end of file. Returns the exit code."""
    die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    sys.stdout.flush()
    os.dup2(2, 1)  # the parent's stdout may be one JSON object: keep worker chatter off it
    target: Callable | None = None
    cpu0 = _cpu_s()
    init_cpu = run_cpu = 0.0
    while True:
        message = _recv(task_fd)
        if message is None:
            cpu = {"cpu_s": _cpu_s() - cpu0, "init_cpu_s": init_cpu, "run_cpu_s": run_cpu}
            _send(result_fd, ("stats", -1, cpu))
            return 0
        if message[0] == "init":
            _, target, initializer, init_arg = message
            if initializer is not None:
                c = _cpu_s()
                try:
                    initializer(init_arg)
                except Exception:
                    _send(result_fd, ("failed", -1, _describe_exception()))
                    return 1
                init_cpu += _cpu_s() - c
            continue
        for index, item in message[1]:
            c = _cpu_s()
            try:
                result = target(item)
            except Exception:
                _send(result_fd, ("failed", index, _describe_exception()))
                return 1
            run_cpu += _cpu_s() - c
            _send(result_fd, ("done", index, result))


def _cpu_s() -> float:
    """This process's CPU seconds (user + system) so far, at nanosecond resolution
    (`os.times` counts 10 ms ticks, as long as many items)."""
    return time.process_time()


def _describe_exception() -> str:
    exc = sys.exc_info()[1]
    last = traceback.format_exception_only(type(exc), exc)[-1].strip()
    return last + "\n" + traceback.format_exc()


# --------------------------------------------------------------------------------- parent side


@dataclass
class _Worker:
    pid: int
    task_fd: int  # we write tasks here
    result_fd: int  # we read results here
    proc: subprocess.Popen | None = None  # spawn only
    buffer: bytearray = field(default_factory=bytearray)
    chunks: deque = field(default_factory=deque)  # items left in each chunk it holds, oldest first
    running: set = field(default_factory=set)  # indices handed to it and not yet returned
    exit_status: str = ""

    def parent_fds(self) -> list[int]:
        return [self.task_fd, self.result_fd]


@dataclass
class PoolStats:
    """What one `run_pool` call measured; times [s] from its start, CPU [s] per process."""

    start_method: str = ""
    workers: int = 0
    wall_s: float = 0.0  # the whole call, until every worker is reaped
    parent_init_s: float = 0.0  # the initializer run in the parent before forking (fork only)
    started_s: list = field(default_factory=list)  # per worker: when it was started
    first_result_s: list = field(default_factory=list)  # per worker: its first result (None: none)
    last_result_s: list = field(default_factory=list)  # per worker: its last result
    items: list = field(default_factory=list)  # per worker: items it returned
    cpu_s: list = field(default_factory=list)  # per worker: its own CPU from the first message on
    init_cpu_s: list = field(default_factory=list)  # per worker: of which the initializer (spawn)
    run_cpu_s: list = field(default_factory=list)  # per worker: of which inside `target`
    parent_wait_s: float = 0.0  # the parent blocked in select, waiting for a result
    parent_consumer_s: float = 0.0  # the caller held the generator (between a yield and the next)
    parent_cpu_s: float = 0.0  # the parent's CPU during the call

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


_LAST_STATS: list[PoolStats] = []


def last_stats() -> PoolStats | None:
    """The statistics of the latest `run_pool` call of this process that finished (None: none)."""
    return _LAST_STATS[-1] if _LAST_STATS else None


def _python_path() -> str:
    root = str(Path(__file__).resolve().parents[2])
    return os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH", "")) if p)


def _start_spawn() -> _Worker:
    task_r, task_w = os.pipe()
    res_r, res_w = os.pipe()
    cmd = [sys.executable, "-m", "sim.batch.local_pool", str(task_r), str(res_w), str(os.getpid())]
    env = {**os.environ, "PYTHONPATH": _python_path()}
    proc = subprocess.Popen(cmd, pass_fds=(task_r, res_w), env=env, stdin=subprocess.DEVNULL)
    os.close(task_r)
    os.close(res_w)
    return _Worker(proc.pid, task_w, res_r, proc)


def _start_fork(close_in_child: Sequence[int]) -> _Worker:
    task_r, task_w = os.pipe()
    res_r, res_w = os.pipe()
    parent = os.getpid()
    with warnings.catch_warnings():  # Python >= 3.12 warns about the idle BLAS threads (see above)
        warnings.filterwarnings("ignore", message=r".*multi-threaded.*fork", category=DeprecationWarning)
        pid = os.fork()
    if pid == 0:  # the worker: never returns into the caller's code
        code = 1
        try:
            for fd in (task_w, res_r, *close_in_child):
                try:
                    os.close(fd)
                except OSError:
                    pass
            code = serve(task_r, res_w, parent)
        except BaseException:  # noqa: BLE001 - a worker must never unwind into the parent's code
            traceback.print_exc()
        finally:
            for stream in (sys.stdout, sys.stderr):
                try:
                    stream.flush()
                except (OSError, ValueError):
                    pass
            os._exit(code)
    os.close(task_r)
    os.close(res_w)
    return _Worker(pid, task_w, res_r)


def _reap(w: _Worker, timeout_s: float) -> None:
    """Wait for `w` to exit (killing it after `timeout_s`) and note how it ended."""
    if w.exit_status:
        return
    deadline = time.monotonic() + timeout_s
    while True:
        if w.proc is not None:
            code = w.proc.poll()
            status = None if code is None else code
        else:
            done, raw = os.waitpid(w.pid, os.WNOHANG)
            status = None if done == 0 else os.waitstatus_to_exitcode(raw)
        if status is not None:
            w.exit_status = f"exit code {status}" if status >= 0 else f"killed by signal {-status}"
            return
        if time.monotonic() >= deadline:
            try:
                os.kill(w.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            deadline = time.monotonic() + 5.0
        time.sleep(0.01)


def run_pool(
    items: Sequence[Any],
    target: Callable[[Any], Any],
    workers: int,
    *,
    initializer: Callable[[Any], None] | None = None,
    init_arg: Any = None,
    chunksize: int = 1,
    depth: int = 2,
    start: str = "auto",
    close_in_child: Sequence[int] = (),
    label: Callable[[Any], str] = repr,
) -> Iterator[Any]:
    """Run `target(item)` for every item on `workers` processes; yield results as they finish.

    `target` and `initializer` must be importable module-level functions. With fork, the
    initializer runs here, once, before the workers start; with spawn, in every worker.
    `close_in_child`: descriptors a forked worker must not keep (a lock, an open results file).
    A failing item or a dying worker raises `WorkerError`; leaving the generator early (an
    error, an interrupt, `close()`) kills the workers. Every worker is reaped before the
    generator finishes.
    """
    if workers < 1 or chunksize < 1 or depth < 1:
        raise ValueError(f"workers, chunksize and depth must be >= 1, got {workers}, {chunksize}, {depth}")
    method = start_method(start)
    t0, cpu0 = time.perf_counter(), time.process_time()
    stats = PoolStats(start_method=method, workers=min(workers, len(items)))
    if method == "fork" and initializer is not None:
        initializer(init_arg)
    stats.parent_init_s = time.perf_counter() - t0
    pending = _Chunks(items, chunksize, workers)
    pool: list[_Worker] = []

    def died(w: _Worker) -> WorkerError:
        _reap(w, 1.0)
        what = label(items[min(w.running)]) if w.running else "between tasks"
        return WorkerError(f"worker pid {w.pid} died ({w.exit_status}) while running {what}")

    sel = selectors.DefaultSelector()
    clean = False
    try:
        for _ in range(min(workers, len(items))):
            stats.started_s.append(time.perf_counter() - t0)
            if method == "fork":
                inherited = [*close_in_child, sel.fileno()] + [fd for w in pool for fd in w.parent_fds()]
                w = _start_fork(inherited)
                _send(w.task_fd, ("init", target, None, None))
            else:
                w = _start_spawn()
                _send(w.task_fd, ("init", target, initializer, init_arg))
            pool.append(w)
            sel.register(w.result_fd, selectors.EVENT_READ, w)
        for w in pool:  # one chunk each first, so no started worker is left without work...
            _feed(w, pending, 1, died)
        for w in pool:  # ...then up to `depth`
            _feed(w, pending, depth, died)
        for w in pool:
            if not w.chunks:  # a safety net: the first pass gives every started worker a chunk
                _stop_feeding(w)
        n = len(pool)
        stats.first_result_s, stats.last_result_s, stats.items = [None] * n, [None] * n, [0] * n
        stats.cpu_s, stats.init_cpu_s, stats.run_cpu_s = [None] * n, [None] * n, [None] * n
        slot = {w.pid: k for k, w in enumerate(pool)}
        busy = len(pool)
        while busy:
            tw = time.perf_counter()
            events = sel.select()
            stats.parent_wait_s += time.perf_counter() - tw
            for event, _ in events:
                w: _Worker = event.data
                chunk = os.read(w.result_fd, 1 << 16)
                if not chunk:
                    sel.unregister(w.result_fd)
                    busy -= 1
                    if w.running or pending:
                        raise died(w)
                    continue
                w.buffer += chunk
                for message in _messages(w):
                    if message[0] == "failed":
                        _, index, text = message
                        where = "while starting" if index < 0 else f"on {label(items[index])}"
                        raise WorkerError(f"worker pid {w.pid} failed {where}: {text}")
                    k = slot[w.pid]
                    if message[0] == "stats":
                        cpu = message[2]
                        stats.cpu_s[k], stats.init_cpu_s[k] = cpu["cpu_s"], cpu["init_cpu_s"]
                        stats.run_cpu_s[k] = cpu["run_cpu_s"]
                        continue
                    _, index, result = message
                    now = time.perf_counter() - t0
                    if stats.first_result_s[k] is None:
                        stats.first_result_s[k] = now
                    stats.last_result_s[k] = now
                    stats.items[k] += 1
                    w.running.discard(index)
                    w.chunks[0] -= 1
                    if w.chunks[0] == 0:
                        w.chunks.popleft()
                        _feed(w, pending, depth, died)
                        if not w.chunks:
                            _stop_feeding(w)
                    ty = time.perf_counter()
                    yield result
                    stats.parent_consumer_s += time.perf_counter() - ty
        clean = True
    finally:
        sel.close()
        for w in pool:
            for fd in w.parent_fds():
                if fd >= 0:
                    try:
                        os.close(fd)
                    except OSError:
                        pass
            if not clean:
                try:
                    os.kill(w.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
        for w in pool:
            _reap(w, STOP_GRACE_S)
        stats.wall_s = time.perf_counter() - t0
        stats.parent_cpu_s = time.process_time() - cpu0
        _LAST_STATS[:] = [stats]


class _Chunks:
    """Items in order, handed out in chunks of at most `size`; a chunk is never more than a
    quarter of what is left per worker (guided scheduling), so the last chunks are small and
    no worker sits idle while another still holds a long queue."""

    def __init__(self, items: Sequence[Any], size: int, workers: int) -> None:
        self._items, self._size, self._workers, self._next = items, size, workers, 0

    def __bool__(self) -> bool:
        return self._next < len(self._items)

    def popleft(self) -> list[tuple[int, Any]]:
        left = len(self._items) - self._next
        n = max(1, min(self._size, left // (4 * self._workers)))
        start, self._next = self._next, self._next + n
        return [(k, self._items[k]) for k in range(start, start + n)]


def _feed(w: _Worker, pending: _Chunks, depth: int, died: Callable[[_Worker], WorkerError]) -> None:
    """Hand `w` chunks until it holds `depth`; a worker found dead (its task pipe closed) is
    reported by `died` as dying while running the oldest item it holds, as when its result
    pipe closes first (which of the two the parent meets first is a race)."""
    while pending and len(w.chunks) < depth:
        chunk = pending.popleft()
        try:
            _send(w.task_fd, ("run", chunk))
        except BrokenPipeError:
            raise died(w) from None
        w.chunks.append(len(chunk))
        w.running.update(k for k, _ in chunk)


def _stop_feeding(w: _Worker) -> None:
    """Close `w`'s task pipe: end of file tells it to stop once its chunks are done."""
    if w.task_fd >= 0:
        os.close(w.task_fd)
        w.task_fd = -1


def _messages(w: _Worker) -> Iterator[tuple]:
    """Complete messages in `w`'s buffer, removed from it."""
    buf = w.buffer
    while len(buf) >= _HEADER.size:
        n = _HEADER.unpack_from(buf)[0]
        if len(buf) < _HEADER.size + n:
            return
        body = bytes(buf[_HEADER.size : _HEADER.size + n])
        del buf[: _HEADER.size + n]
        yield pickle.loads(body)


if __name__ == "__main__":  # a spawned worker: python -m sim.batch.local_pool TASK_FD RESULT_FD PARENT_PID
    sys.exit(serve(int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])))
