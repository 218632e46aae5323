"""Checked writes of the files a command makes (PNG figures, reports, tables): every write,
flush and close is checked, and a failure is one `OutputError` naming the file and the reason.
`check_writable` proves a recording's path before a run (here, not in sim/recording.py, so that
the check needs no rerun: sim/pipeline.py imports rerun only in its recording process).

Why not `fig.savefig(path)`: matplotlib hands the file to Pillow, which lets a failed write pass
silently (`--png /dev/full` printed "wrote /dev/full" and exited 0). A figure is rendered into
memory first and then written here. A regular file left half-written by a failure is removed.
"""

from __future__ import annotations

import errno
import io
import os
from pathlib import Path


class OutputError(OSError):
    """A file could not be written (the message names it and says why)."""


class RecordingPathError(OSError):
    """The recording file cannot be written there."""


def check_writable(path: str | os.PathLike) -> Path:
    """Make the parent directories and prove `path` can be written, or raise RecordingPathError.

    Done before rerun opens the file: rerun reports a failed write only as a warning on stderr.
    """
    path = Path(path)
    if path.is_dir():
        raise RecordingPathError(f"cannot write the recording {str(path)!r}: it is a directory")
    existed = path.exists()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        # Non-blocking open: a FIFO nobody reads is an error now (ENXIO), not a hang before the run.
        os.close(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND | os.O_NONBLOCK | os.O_CLOEXEC, 0o644))
    except OSError as exc:
        reason = exc.strerror or str(exc)
        if exc.errno == errno.ENXIO and path.is_fifo():
            reason = "it is a FIFO that nothing reads"
        raise RecordingPathError(f"cannot write the recording {str(path)!r}: {reason}") from None
    if not existed:
        path.unlink()
    return path


def write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write `data` to `path` (parent folders made), checked; returns the path."""
    path = Path(path)
    try:
        if path.is_dir():
            raise IsADirectoryError(21, "it is a directory")
        path.parent.mkdir(parents=True, exist_ok=True)
        # Non-blocking open: a FIFO nobody reads is an error now (ENXIO), not a hang.
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_NONBLOCK | os.O_CLOEXEC, 0o644)
        os.set_blocking(fd, True)
        with open(fd, "wb") as fh:  # a failed write, flush or close raises here
            fh.write(data)
    except OSError as exc:
        try:
            if path.is_file() and not path.is_symlink():
                path.unlink()  # half a file is no file
        except OSError:
            pass
        reason = exc.strerror or str(exc)
        if exc.errno == errno.ENXIO and path.is_fifo():
            reason = "it is a FIFO that nothing reads"
        raise OutputError(f"cannot write {str(path)!r}: {reason}") from None
    return path


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write `text` (UTF-8) to `path`, checked."""
    return write_bytes(path, text.encode("utf-8"))


def save_figure(fig, path: str | os.PathLike, fmt: str | None = None, **savefig_kwargs) -> Path:
    """`fig.savefig` into memory, then a checked write. `fmt`: the image format (default: the
    file's suffix, PNG without one)."""
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"cannot write {str(path)!r}: it is a directory")
    fmt = fmt or path.suffix[1:].lower() or "png"
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, **savefig_kwargs)
    return write_bytes(path, buf.getvalue())
