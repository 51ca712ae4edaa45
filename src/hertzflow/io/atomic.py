"""Atomic file updates: write beside the target, fsync, rename over it.

A process killed at any instant leaves either the old file or the new one,
never a half-written file (POSIX ``rename`` is atomic within a file system).
"""
from __future__ import annotations

import contextlib
import os
import shutil
from pathlib import Path


@contextlib.contextmanager
def replacing(path, copy_existing=False):
    """Yield a temporary path to write; on success it replaces ``path`` atomically.

    With ``copy_existing`` the temporary file starts as a copy of ``path``
    (to append to it).  On an exception the temporary file is removed and
    ``path`` is untouched.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        if copy_existing and path.exists():
            shutil.copyfile(path, tmp)
        yield tmp
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
        _fsync_dir(path.parent)
    finally:
        if tmp.exists():
            tmp.unlink()


def _fsync_dir(directory):
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without directory fds
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def remove_stale(directory, name):
    """Remove temporary files a killed run of ``name`` left in ``directory``.

    They are hidden (``.<name>...tmp`` or ``.<name>_NNNNN.<pid>`` for the VTK
    series) and never the real files, which a kill leaves complete.
    """
    directory = Path(directory)
    if not directory.is_dir():
        return []
    gone = []
    for folder in (directory, directory / f"{name}_vtk"):
        if folder.is_dir():
            for p in folder.glob(f".{name}*"):
                p.unlink(missing_ok=True)
                gone.append(p)
    return gone
