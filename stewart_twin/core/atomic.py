"""Atomic file writing: a file (or a set of files) appears complete or not at all.

Everything is first written completely next to its destination (same file system), flushed to
disk, then moved into place with :func:`os.replace`. An exception or a KeyboardInterrupt before
that leaves the destination untouched (the previous complete file(s), or none) and removes the
temporary file(s). For a set, Ctrl-C (SIGINT) is blocked during the few renames.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import tempfile
import threading
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path

__all__ = ["Writer", "write_atomic", "write_atomic_set"]

Writer = Callable[[Path], None]
"""Writes one complete file at the given (staging) path."""


def write_atomic(path: str | os.PathLike[str], data: bytes | str) -> Path:
    """Write ``data`` (``str`` as UTF-8, no newline translation) to ``path`` atomically.

    The parent directory is created if missing. Returns the path.
    """
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    raw = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(raw)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return p


@contextlib.contextmanager
def _sigint_blocked() -> Iterator[None]:
    """Defer SIGINT while the block runs (main thread on POSIX only; else a no-op)."""
    can = (
        hasattr(signal, "pthread_sigmask") and threading.current_thread() is threading.main_thread()
    )
    if not can:
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def write_atomic_set(
    out_dir: str | os.PathLike[str], writers: Mapping[str, Writer | bytes | str]
) -> list[Path]:
    """Write a set of files into ``out_dir`` so that the set appears complete or not at all.

    Parameters
    ----------
    out_dir : path
        Destination folder (created if missing).
    writers : mapping of file name -> callable(path), bytes or str
        A callable writes its whole file at the staging path it is given; bytes and str
        (UTF-8) are the file's content.

    Returns
    -------
    list of Path
        The final paths, in ``writers`` order.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=".staging-", dir=out))
    try:
        for name, write in writers.items():
            if isinstance(write, str):
                (stage / name).write_bytes(write.encode("utf-8"))
            elif isinstance(write, bytes):
                (stage / name).write_bytes(write)
            else:
                write(stage / name)
            if not (stage / name).is_file():
                raise RuntimeError(f"writer for {name} produced no file")
        for name in writers:
            with open(stage / name, "rb") as fh:
                os.fsync(fh.fileno())
        final = [out / name for name in writers]
        with _sigint_blocked():
            for name, dst in zip(writers, final, strict=True):
                os.replace(stage / name, dst)
        return final
    finally:
        shutil.rmtree(stage, ignore_errors=True)
