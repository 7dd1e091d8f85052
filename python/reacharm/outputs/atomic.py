"""Atomic writes: a result directory or file is either the old one or the complete new one.

:func:`write_atomically` and :class:`Staging` fill a fresh hidden directory next to the
destination and swap it in when it is complete; :func:`replace_file` does the same for one
file. An interrupted or failed write leaves the previous results as they were.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path

__all__ = ["write_atomically", "staging_dir", "swap_in", "replace_file", "umask"]


def umask() -> int:
    """The process's umask (read without changing it for good)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def staging_dir(dest: Path) -> Path:
    """A fresh hidden directory next to ``dest`` (same file system: the swap is a rename)."""
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=f".{dest.name}.tmp-", dir=dest.parent))


def swap_in(tmp: Path, dest: Path, owned: Sequence[str] | None = None) -> None:
    """Replace ``dest`` by the filled ``tmp``.

    With ``owned`` (the entry names the new content is responsible for), the other entries
    of the old ``dest``, such as the files of another command, are carried over; without it
    the whole directory is replaced.
    """
    tmp, dest = Path(tmp), Path(dest)
    if owned is not None and dest.is_dir():
        for entry in dest.iterdir():
            if entry.name not in owned and not (tmp / entry.name).exists():
                copy = shutil.copytree if entry.is_dir() else shutil.copy2
                copy(entry, tmp / entry.name)
    os.chmod(tmp, 0o777 & ~umask())  # mkdtemp makes it private; results are not
    if dest.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{dest.name}.old-", dir=dest.parent))
        os.rename(dest, old / "previous")
        try:
            os.rename(tmp, dest)
        except BaseException:
            os.rename(old / "previous", dest)
            raise
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.rename(tmp, dest)


def write_atomically(dest: Path, fill: Callable[[Path], None], owned: Sequence[str] | None = None) -> Path:
    """Fill a fresh temp dir next to ``dest``, then swap it in (:func:`swap_in`); ``dest`` is intact on failure."""
    dest = Path(dest)
    tmp = staging_dir(dest)
    try:
        fill(tmp)
        swap_in(tmp, dest, owned)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return dest


def replace_file(dest: Path, write: Callable[[Path], object]) -> Path:
    """Write ``dest`` through a temp file in the same directory, then rename: never a half file."""
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=dest.suffix, dir=dest.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        os.chmod(tmp, 0o666 & ~umask())  # mkstemp makes it private; results are not
        os.replace(tmp, dest)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return dest
