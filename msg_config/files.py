"""Crash-safe file writing and size-capped reading, shared by every package (no ROS import).

Every file a run depends on (genomes, checkpoints, statistics, ``config.yaml``,
champions) is written by :func:`write_text_atomic`: a temporary file in the
same directory, flushed and fsynced, renamed over the target with
``os.replace`` and the directory fsynced, so a kill or a power loss leaves
either the old file or the new one, never half of either.  Appends
(:func:`append_text_durable`) are fsynced too.  Readers of files that may come
from anyone use :func:`read_text_capped`, which refuses a file over its size
cap before reading it.
"""

from __future__ import annotations

import os
import signal
import tempfile
from pathlib import Path

TMP_SUFFIX = ".tmp"
PAUSE_BEFORE_RENAME_ENV = "BIPED_PAUSE_BEFORE_RENAME"   # see _pause_for_tests
PAUSED_LINE = "paused before rename:"


class FileTooLarge(OSError):
    """A file is larger than the cap its reader allows."""


def _process_umask() -> int:
    mask = os.umask(0o022)   # reading the umask means setting it: done once, at import
    os.umask(mask)
    return mask


_UMASK = _process_umask()


def fsync_directory(path: str | Path) -> None:
    """Make a rename or a new file in ``path`` durable (a no-op where directories can't sync)."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass   # some file systems refuse fsync on a directory; the rename itself still happened
    finally:
        os.close(fd)


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Replace ``path`` by ``text`` (UTF-8) atomically and durably; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=TMP_SUFFIX)
    try:
        # mkstemp makes the file 0600; a genome or checkpoint is an ordinary file (umask).
        os.fchmod(fd, 0o666 & ~_UMASK)
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        _pause_for_tests(path)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    fsync_directory(path.parent)
    return path


def append_text_durable(path: str | Path, text: str) -> None:
    """Append ``text`` to ``path`` and fsync it (a new file's directory entry too)."""
    path = Path(path)
    new = not path.exists()
    with path.open("a", encoding="utf-8") as handle:
        handle.write(text)
        handle.flush()
        os.fsync(handle.fileno())
    if new:
        fsync_directory(path.parent)


def read_text_capped(path: str | Path, max_bytes: int) -> str:
    """Read a UTF-8 text file of at most ``max_bytes``.

    Raises :class:`FileTooLarge` (an OSError) before reading a larger file,
    OSError when it cannot be read and UnicodeDecodeError for non-UTF-8 bytes.
    """
    path = Path(path)
    with path.open("rb") as handle:
        # Read one byte past the cap: a file growing after a stat is caught too.
        data = handle.read(max_bytes + 1)
    if len(data) > max_bytes:
        raise FileTooLarge(f"{path}: larger than the {max_bytes}-byte limit for this file")
    return data.decode("utf-8")


def remove_stale_temporaries(folder: str | Path) -> list[Path]:
    """Delete the temporary files a killed writer left in ``folder``; returns them.

    Only names this module makes (``.<name>.<random>.tmp``) are touched.
    """
    removed = []
    folder = Path(folder)
    if not folder.is_dir():
        return removed
    for tmp in folder.glob(f".*{TMP_SUFFIX}"):
        try:
            tmp.unlink()
            removed.append(tmp)
        except OSError:
            pass   # another process's file, or already gone: a leftover never blocks a run
    return removed


def _pause_for_tests(path: Path) -> None:
    # Set to a file name, the writer of that name stops here (temporary file written and
    # fsynced, not yet renamed), says so on stderr and waits to be killed: how the tests
    # kill a process at exactly this moment without guessing it with sleeps.
    if os.environ.get(PAUSE_BEFORE_RENAME_ENV) != path.name:
        return
    os.write(2, f"{PAUSED_LINE} {path}\n".encode())
    while True:
        signal.pause()
