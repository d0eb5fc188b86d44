"""Atomic file output: a result is either absent or whole, never half-written."""

from __future__ import annotations

import io
import os
import tempfile
from pathlib import Path
from typing import Any

__all__ = ["atomic_write", "error_log_path", "save_figure", "write_error_log"]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename.

    The file gets the permissions a plain ``open(path, "wb")`` would give (``0o666`` less the
    umask), not the ``0o600`` of a temporary file.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def save_figure(fig: Any, path: Path, *, dpi: int = 110) -> None:
    """Render a matplotlib figure to PNG in memory, then :func:`atomic_write` it."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    atomic_write(Path(path), buf.getvalue())


def error_log_path(folder: Path | None = None) -> Path:
    """Where to keep the traceback of an unexpected error: ``folder/error.log`` for a run that
    has a results folder (the traceback belongs with the results it interrupted, and is what
    one sends in a bug report with them), else ``triplex-error-YYYYmmdd-HHMMSS-PID.log`` in the
    system's temporary folder (``$TMPDIR``, ``/tmp``): a command that failed before writing
    anything must not start writing into the user's folders, which may also be read-only."""
    if folder is not None:
        return Path(folder) / "error.log"
    import time

    stamp = time.strftime("%Y%m%d-%H%M%S")
    return Path(tempfile.gettempdir()) / f"triplex-error-{stamp}-{os.getpid()}.log"


def write_error_log(path: Path, exc: BaseException, argv: Any = None) -> Path:
    """Append ``exc``'s traceback (with the command line and versions) to ``path``; returns it."""
    import datetime
    import platform
    import sys
    import traceback

    from triplex._version import __version__

    head = (
        f"--- {datetime.datetime.now(datetime.UTC).isoformat(timespec='seconds')} "
        f"triplex {__version__}, Python {platform.python_version()}, {platform.platform()}\n"
        f"command: {' '.join(map(str, sys.argv if argv is None else argv))}\n"
    )
    text = head + "".join(traceback.format_exception(exc)) + "\n"
    with open(path, "a", encoding="utf-8") as f:
        f.write(text)
    return Path(path)
