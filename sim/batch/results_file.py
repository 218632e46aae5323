"""The experiment results file: one JSON object per line, read defensively, written safely.

Row schema (shared with the report; `ROW_FIELDS` in this order, keyed by `ROW_KEY`):

    world, scenario_row, algorithm, seed        the key
    clearance_m, objective, robot                one value per file
    cell_size_m, frame, origin_m, start, goal    the problem (poses in the map frame)
    status, error, valid, metrics, path          the plan ("ok" or the planning error's class)
    wall_time_s, reference_length_m, execution   timing, the scenario's optimum, the physics run

Reading (`scan`, `read_rows`): every line must be UTF-8 JSON (no NUL bytes, no byte-order mark)
holding a row that passes `validate_row`. A line that does not is *skipped*: it is reported
once on the `sim.results` logger (one warning line, with its line number), it never counts as
done, so a resumed run plans its key again. A last line without its newline is a write cut
short (a killed run): readers ignore it quietly, and a writer cuts it off (`repair_tail`)
before appending. Rows of the runner's previous format (no scenario_row, objective, robot,
frame, origin_m, reference_length_m, execution) are read as what they were: the default robot,
Eq. 33, the grid frame, no scenario, no execution.

Writing (`Appender`): each row is validated, then written with one `write` call and flushed,
so a SIGKILL loses at most the row being written; fsync runs at most every `sync_interval_s`
and on close (a power cut may lose the last fraction of a second of rows, whose keys are simply
run again, or leave NUL bytes, which reading skips).

Locking (`ResultsLock`): a run holds an exclusive `fcntl.flock` on the results file itself
(its real file: symlinks resolved, so every name of the file meets the same lock) while it reads
and appends. A second run on the same file fails at once with `ResultsLocked`, naming the
holder's pid (from /proc/locks). The kernel drops a flock when its holder dies, even by
SIGKILL, and there is no sidecar: nothing is left behind.

Only a regular file, or a name not yet taken, is a results file (`results_path`): a device,
a FIFO or a directory is refused before anything is created or read.
"""

from __future__ import annotations

import json
import logging
import math
import os
import stat
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

log = logging.getLogger("sim.results")

ROW_KEY = ("world", "scenario_row", "algorithm", "seed")
ROW_FIELDS = (
    "world", "scenario_row", "algorithm", "seed",
    "clearance_m", "objective", "robot",
    "cell_size_m", "frame", "origin_m", "start", "goal",
    "status", "error", "valid", "metrics", "path",
    "wall_time_s", "reference_length_m", "execution",
)
METRIC_KEYS = (
    "length_m", "nodes", "turn_rad", "planning_time_s", "motion_time_s", "objective_s", "executed_time_s",
)
# DESIGN.md's `execution` object (sim.run_report.CONTRACT_KEYS, repeated: reading stays light).
EXECUTION_KEYS = (
    "predicted_eq33_s", "predicted_trajectory_s", "simulated_s", "collisions",
    "max_cross_track_m", "final_position_error_m", "real_time_factor", "rrd",
)
OBJECTIVES = ("eq33", "executed")
# What the previous row format lacks, and what those rows were.
LEGACY_DEFAULTS = {
    "scenario_row": None, "objective": "eq33", "robot": "default", "frame": "grid",
    "origin_m": [0.0, 0.0], "reference_length_m": None, "execution": None,
}
MAX_WARNINGS = 10  # malformed lines reported one by one per read; the rest in one summary line


class RowError(ValueError):
    """A line that is not a valid results row (the message says why)."""


class ResultsLocked(RuntimeError):
    """Another process holds the results file's lock."""


def row_key(row: dict) -> tuple:
    return tuple(row[k] for k in ROW_KEY)


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _integer(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _pair(v) -> bool:
    return isinstance(v, list) and len(v) == 2 and _number(v[0]) and _number(v[1])


def _check(ok: bool, name: str, value, expected: str) -> None:
    if not ok:
        text = repr(value)
        raise RowError(f"{name} must be {expected}, got {text[:60] + '...' if len(text) > 60 else text}")


def _check_metrics(m) -> None:
    _check(isinstance(m, dict), "metrics", m, "an object")
    for k in METRIC_KEYS:
        _check(k in m and _number(m[k]), f"metrics.{k}", m.get(k), "a finite number")
    _check(_integer(m["nodes"]) and m["nodes"] >= 2, "metrics.nodes", m["nodes"], "an integer >= 2")


def _check_execution(e) -> None:
    _check(isinstance(e, dict), "execution", e, "an object")
    missing = [k for k in EXECUTION_KEYS if k not in e]
    if missing:
        raise RowError(f"execution lacks {', '.join(missing)}")
    status = e.get("status", "ok")
    _check(isinstance(status, str) and bool(status), "execution.status", status, "a string")
    _check(e.get("error") is None or isinstance(e.get("error"), str), "execution.error", e.get("error"),
           "a string or null")
    if status == "ok":
        for k in ("predicted_eq33_s", "predicted_trajectory_s", "simulated_s", "max_cross_track_m",
                  "final_position_error_m"):
            _check(_number(e[k]), f"execution.{k}", e[k], "a finite number")
        _check(_integer(e["collisions"]) and e["collisions"] >= 0, "execution.collisions", e["collisions"],
               "an integer >= 0")
    _check(e["rrd"] is None or isinstance(e["rrd"], str), "execution.rrd", e["rrd"], "a path or null")


def validate_row(obj) -> dict:
    """`obj` as a results row (a legacy row completed), or `RowError` saying what is wrong."""
    if not isinstance(obj, dict):
        raise RowError(f"a row must be a JSON object, got {type(obj).__name__}")
    row = dict(obj)
    if all(k not in row for k in LEGACY_DEFAULTS):  # the previous format: complete it
        row.update({k: (list(v) if isinstance(v, list) else v) for k, v in LEGACY_DEFAULTS.items()})
    missing = [k for k in ROW_FIELDS if k not in row]
    if missing:
        raise RowError(f"missing {', '.join(missing)}")
    _check(isinstance(row["world"], str) and bool(row["world"]), "world", row["world"], "a non-empty string")
    sr = row["scenario_row"]
    _check(sr is None or (_integer(sr) and sr >= 0), "scenario_row", sr, "an integer >= 0 or null")
    _check(isinstance(row["algorithm"], str) and bool(row["algorithm"]), "algorithm", row["algorithm"],
           "a non-empty string")
    _check(_integer(row["seed"]) and row["seed"] >= 0, "seed", row["seed"], "an integer >= 0")
    _check(_number(row["clearance_m"]) and row["clearance_m"] >= 0, "clearance_m", row["clearance_m"],
           "a finite number >= 0")
    _check(row["objective"] in OBJECTIVES, "objective", row["objective"], " or ".join(OBJECTIVES))
    _check(isinstance(row["robot"], str) and bool(row["robot"]), "robot", row["robot"], "a non-empty string")
    _check(_number(row["cell_size_m"]) and row["cell_size_m"] > 0, "cell_size_m", row["cell_size_m"],
           "a finite number > 0")
    _check(row["frame"] in ("grid", "map"), "frame", row["frame"], "'grid' or 'map'")
    for k in ("origin_m", "start", "goal"):
        _check(_pair(row[k]), k, row[k], "[x, y] of finite numbers")
    status = row["status"]
    _check(isinstance(status, str) and bool(status), "status", status, "a non-empty string")
    _check(row["error"] is None or isinstance(row["error"], str), "error", row["error"], "a string or null")
    _check(isinstance(row["valid"], bool), "valid", row["valid"], "true or false")
    for k in ("wall_time_s", "reference_length_m"):
        _check(row[k] is None or (_number(row[k]) and row[k] >= 0), k, row[k], "a number >= 0 or null")
    if status == "ok":
        _check_metrics(row["metrics"])
        path = row["path"]
        _check(isinstance(path, list) and len(path) >= 2 and all(_pair(p) for p in path), "path", path,
               "a list of >= 2 [x, y] points")
        _check(len(path) == row["metrics"]["nodes"], "path", f"{len(path)} points", "metrics.nodes points")
        if row["execution"] is not None:
            _check_execution(row["execution"])
    else:
        for k in ("metrics", "path", "execution"):
            _check(row[k] is None, k, row[k], f"null when status is {status!r}")
        _check(row["valid"] is False, "valid", row["valid"], f"false when status is {status!r}")
    return row


def _parse_line(raw: bytes, validate=validate_row) -> dict:
    """One line (without its newline) as a row (checked by `validate`), or `RowError`."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise RowError(f"not UTF-8 text (byte 0x{raw[exc.start]:02x} at column {exc.start + 1})") from None
    if "\x00" in text:
        raise RowError(f"NUL bytes (column {text.index(chr(0)) + 1})")
    if text.startswith("\ufeff"):
        raise RowError("starts with a byte-order mark")
    try:
        obj = json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise RowError(f"not JSON ({exc.msg} at column {exc.colno})") from None
    except RecursionError:
        raise RowError("not JSON (nested too deeply)") from None
    return validate(obj)


def _reject_constant(name: str):
    raise RowError(f"non-finite number {name}")


@dataclass
class Scan:
    """What a read of a results file found."""

    rows: list[dict] = field(default_factory=list)  # valid rows, in file order
    malformed: list[tuple[int, str]] = field(default_factory=list)  # (line number, reason)
    torn_tail: bool = False  # the last line has no newline (a write cut short)


def scan(path: str | os.PathLike, validate=validate_row) -> Scan:
    """Read every line of `path` (missing file: nothing), sorting good rows from bad lines.

    `validate` checks one parsed row (default: a single-robot row; the fleet batch passes its
    own, `sim.batch.fleet_task.validate_fleet_row`)."""
    result = Scan()
    real = results_path(path)  # a device or a FIFO would be read without end
    if not real.exists():
        return result
    with open(_open_regular(real, os.fspath(path), os.O_RDONLY), "rb") as fh:
        lines = fh.read().split(b"\n")
    result.torn_tail = lines[-1] != b""
    for lineno, raw in enumerate(lines[:-1], start=1):
        if not raw.strip(b" \t\r"):
            continue  # blank lines carry nothing
        try:
            result.rows.append(_parse_line(raw.rstrip(b"\r"), validate))
        except RowError as exc:
            result.malformed.append((lineno, str(exc)))
    return result


def warn_malformed(path: str | os.PathLike, found: Scan) -> None:
    """One warning line per malformed line (the first `MAX_WARNINGS`, then a count)."""
    for lineno, reason in found.malformed[:MAX_WARNINGS]:
        log.warning("%s:%d: malformed row skipped (%s); its run counts as not done", path, lineno, reason)
    rest = len(found.malformed) - MAX_WARNINGS
    if rest > 0:
        log.warning("%s: %d more malformed rows skipped", path, rest)


def read_rows(path: str | os.PathLike, validate=validate_row) -> list[dict]:
    """The valid rows of a results file, in file order; malformed lines are warned about."""
    found = scan(path, validate)
    warn_malformed(path, found)
    return found.rows


def unique_rows(rows: Iterable[dict], key_fields: tuple[str, ...] = ROW_KEY) -> list[dict]:
    """The first row of each key (the values of `key_fields`), in order."""
    seen, out = set(), []
    for row in rows:
        key = tuple(_hashable(row[k]) for k in key_fields)
        if key not in seen:
            seen.add(key)
            out.append(row)
    return out


def _hashable(value):
    return tuple(value) if isinstance(value, list) else value


def repair_tail(path: Path) -> int:
    """Cut a last line that lacks its newline (the writer died mid-write); returns bytes cut."""
    if not path.exists() or path.stat().st_size == 0:
        return 0
    with path.open("rb+") as fh:
        data = fh.read()
        if data.endswith(b"\n"):
            return 0
        keep = data.rfind(b"\n") + 1
        fh.truncate(keep)
        fh.flush()
        os.fsync(fh.fileno())
    return len(data) - keep


def jsonable(value):
    """`value` with numpy scalars as Python numbers, tuples as lists, non-finite floats as None."""
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def encode_row(row: dict, validate=validate_row) -> bytes:
    """`row` as one JSON line (numpy scalars as numbers, non-finite floats as null), checked
    (`validate`) as the readers will parse it: a row they would skip is never written."""
    try:  # fast path: plain Python values (numpy scalars through `default`)
        text = json.dumps(row, allow_nan=False, default=_scalar)
    except ValueError:  # a non-finite float somewhere
        text = json.dumps(jsonable(row), allow_nan=False)
    validate(json.loads(text))
    return text.encode() + b"\n"


def _scalar(value):
    """json.dumps' `default`: a numpy scalar as its Python value."""
    if hasattr(value, "item"):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


class Appender:
    """Append rows (validated) as JSON lines: one write and a flush each, fsync now and then."""

    def __init__(self, path: Path, sync_interval_s: float = 0.5) -> None:
        self._fh = open(path, "ab", buffering=0)  # noqa: SIM115 (closed by close())
        self._interval = sync_interval_s
        self._synced = time.monotonic()

    def fileno(self) -> int:
        return self._fh.fileno()

    def write(self, row: dict) -> None:
        self.write_line(encode_row(row))

    def write_line(self, data: bytes) -> None:
        """Append one line that `encode_row` made (checked already)."""
        view = memoryview(data)
        while view:
            view = view[self._fh.write(view) :]
        now = time.monotonic()
        if now - self._synced >= self._interval:
            os.fsync(self._fh.fileno())
            self._synced = now

    def close(self) -> None:
        if not self._fh.closed:
            os.fsync(self._fh.fileno())
            self._fh.close()


def _kind(mode: int) -> str:
    """What a file of stat mode `mode` is, in words."""
    for test, name in (
        (stat.S_ISDIR, "a directory"), (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
        (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return name
    return "not a regular file"


def results_path(results: str | os.PathLike) -> Path:
    """The real file behind `results` (symlinks resolved), checked to be a regular file or a
    name not yet taken; anything else (a device, a FIFO, a directory, a symlink loop) is a
    `ValueError` naming the path. Nothing is created or opened."""
    given = os.fspath(results)
    real = Path(os.path.realpath(given))
    try:
        st = os.stat(real)
    except FileNotFoundError:
        parent = real.parent
        while not parent.exists() and parent != parent.parent:  # missing folders are made later
            parent = parent.parent
        if not parent.is_dir():
            raise ValueError(f"results file {given!r}: {str(parent)!r} is not a directory") from None
        return real
    except OSError as exc:  # a symlink loop, a name too long, no permission to look
        raise ValueError(f"results file {given!r}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        where = "" if str(real) == os.path.abspath(given) else f" ({real})"
        raise ValueError(f"results file {given!r}{where} is {_kind(st.st_mode)}, not a regular file")
    return real


def _open_regular(real: Path, given: str, flags: int) -> int:
    """`real` opened with `flags` (never following a symlink, never blocking on a FIFO), checked
    to be a regular file on the descriptor itself, so a file swapped in meanwhile is caught."""
    try:
        fd = os.open(real, flags | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC, 0o644)
    except (FileExistsError, FileNotFoundError):
        raise
    except OSError as exc:
        raise ValueError(f"results file {given!r}: {exc.strerror or exc}") from None
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        os.close(fd)
        raise ValueError(f"results file {given!r} is {_kind(st.st_mode)}, not a regular file")
    os.set_blocking(fd, True)
    return fd


def _flock_holder(st: os.stat_result) -> str:
    """The pid holding a flock on the file of `st`, from /proc/locks ("unknown" elsewhere)."""
    try:
        table = Path("/proc/locks").read_text()
    except OSError:
        return "unknown"
    exact = f"{os.major(st.st_dev):02x}:{os.minor(st.st_dev):02x}:{st.st_ino}"
    same_inode = []
    for line in table.splitlines():
        f = line.split()  # "1: FLOCK ADVISORY WRITE <pid> <maj>:<min>:<inode> 0 EOF"; waiters have "->"
        if len(f) >= 6 and f[1] == "FLOCK":
            if f[5] == exact:
                return f[4]
            if f[5].endswith(f":{st.st_ino}"):
                same_inode.append(f[4])
    return same_inode[0] if len(same_inode) == 1 else "unknown"


class ResultsLock:
    """Exclusive flock on the results file itself (its real file) while a run reads and appends.

    Locking the data's own inode, not a sidecar, means every name of it (the path, a symlink to
    it, a hard link) meets the same lock, and nothing is left behind: the kernel drops the lock
    when its holder closes it or dies, even by SIGKILL. The holder's pid is read back from
    /proc/locks for the refusal message. `path` is the real file; read and append through it.
    """

    def __init__(self, results: str | os.PathLike, command: str = "apso experiment") -> None:
        self.results = Path(results)
        self.command = command  # who writes such files, for the refusal message
        self.path = results_path(results)
        self._fd: int | None = None
        self._created = False

    def fileno(self) -> int:
        if self._fd is None:
            raise RuntimeError("the lock is not held")
        return self._fd

    def acquire(self) -> None:
        given = str(self.results)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        for _ in range(8):
            if self._try_lock(given):
                return
        raise ResultsLocked(f"{given} was replaced again and again while it was being locked: run again")

    def _try_lock(self, given: str) -> bool:
        """Lock the file now at `path`: True once held, False when it was replaced meanwhile."""
        import fcntl

        fd = self._open(given)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _flock_holder(os.fstat(fd))
            os.close(fd)
            alias = "" if str(self.path) == os.path.abspath(given) else f" (the file {self.path})"
            raise ResultsLocked(
                f"{given}{alias} is being written by another {self.command} (pid {holder}): wait "
                "for it to finish, or use another --out"
            ) from None
        try:
            now = os.stat(self.path, follow_symlinks=False)
        except OSError:
            now = None
        held = os.fstat(fd)
        if now is None or (now.st_dev, now.st_ino) != (held.st_dev, held.st_ino):
            os.close(fd)  # removed or replaced (a run that made it and wrote nothing) before we locked it
            return False
        if held.st_size == 0:
            # Empty when locked: made by this lock, or by a racer whose own flock then failed (it
            # made the file, we locked first). Either way this holder removes it if it stays empty.
            self._created = True
        self._fd = fd
        return True

    def _open(self, given: str) -> int:
        """The real file opened for reading and writing; `_created` says whether this made it."""
        for _ in range(8):  # a file removed or made by another run between the two opens: again
            try:
                fd = _open_regular(self.path, given, os.O_RDWR | os.O_CREAT | os.O_EXCL)
                self._created = True
                return fd
            except FileExistsError:
                pass
            except FileNotFoundError:  # a folder that takes no new files (/proc)
                raise ValueError(f"results file {given!r}: cannot be created there") from None
            try:
                fd = _open_regular(self.path, given, os.O_RDWR)
                self._created = False
                return fd
            except FileNotFoundError:
                pass
        raise ResultsLocked(f"{given} keeps appearing and vanishing: is another program using it?")

    def release(self) -> None:
        """Drop the lock; a file that was empty when locked and is still empty is removed first
        (still locked, so a run that opened it meanwhile sees it gone and retries)."""
        if self._fd is None:
            return
        if self._created:
            try:
                held, now = os.fstat(self._fd), os.stat(self.path, follow_symlinks=False)
                if held.st_size == 0 and (held.st_dev, held.st_ino) == (now.st_dev, now.st_ino):
                    os.unlink(self.path)
            except OSError:
                pass
        os.close(self._fd)  # closing the last descriptor drops the flock
        self._fd = None

    def __enter__(self) -> ResultsLock:
        self.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.release()
