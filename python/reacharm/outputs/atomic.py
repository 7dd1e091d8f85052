"""Atomic writes: a result directory or file is either the old one or the complete new one.

:func:`write_atomically` (and :func:`staging_dir` + :func:`swap_in`) fill a fresh hidden
directory next to the destination and swap it in when it is complete: on Linux in one
step, ``renameat2(RENAME_EXCHANGE)``, so the destination never stops existing; elsewhere (or
on a file system without it) by two renames. :func:`replace_file` (and :func:`write_bytes`)
does the same for one file, so that even inside a staging directory that is kept (a failed
attempt) a file is complete or absent. An interrupted or failed write leaves the previous results as they were. Staging
directories carry the writer's process id; :func:`clean_stale` removes those whose writer
is gone (killed with SIGKILL, say), never another live writer's.
"""

from __future__ import annotations

import ctypes
import errno
import os
import re
import shutil
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path

from ..engines.verify import process_alive

__all__ = ["write_atomically", "staging_dir", "swap_in", "replace_file", "umask", "clean_stale", "exchange", "write_bytes", "final_path"]

_STAGING = re.compile(r"^\..+\.(?:tmp|old)-(\d+)-[^/]+$")
_NAMED_STAGING = re.compile(r"^\.(.+)\.tmp-\d+-[^/]+$")
_RENAME_EXCHANGE = 2  # linux/fs.h


def umask() -> int:
    """The process's umask (read without changing it for good)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def staging_dir(dest: Path) -> Path:
    """A fresh hidden directory next to ``dest`` (same file system: the swap is a rename)."""
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=f".{dest.name}.tmp-{os.getpid()}-", dir=dest.parent))


def final_path(path) -> str:
    """Where a file being written inside a staging directory ends up (for messages):
    ``res/.quick.tmp-12-ab/runs/a.csv.gz`` -> ``res/quick/runs/a.csv.gz``."""
    parts = Path(path).parts
    return str(Path(*[m.group(1) if (m := _NAMED_STAGING.match(p)) else p for p in parts])) if parts else str(path)


def clean_stale(directory: Path) -> list[Path]:
    """Remove the staging directories in ``directory`` left by writers that no longer run."""
    removed = []
    try:
        entries = list(Path(directory).iterdir())
    except OSError:
        return removed
    for entry in entries:
        m = _STAGING.match(entry.name)
        if m and entry.is_dir() and int(m.group(1)) != os.getpid() and not process_alive(int(m.group(1))):
            shutil.rmtree(entry, ignore_errors=True)
            removed.append(entry)
    return removed


def _renameat2():
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return None
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn.restype = ctypes.c_int
    return fn


_EXCHANGE = _renameat2()
_AT_FDCWD = -100


def exchange(a: Path, b: Path) -> bool:
    """Swap two existing paths in one atomic step; False where the system cannot (then nothing moved)."""
    if _EXCHANGE is None:
        return False
    if _EXCHANGE(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False  # not supported by this kernel or file system
    raise OSError(err, os.strerror(err), str(b))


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
    if dest.exists() and exchange(tmp, dest):
        shutil.rmtree(tmp, ignore_errors=True)  # tmp now holds the previous content
        return
    if dest.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{dest.name}.old-{os.getpid()}-", dir=dest.parent))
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


def replace_file(dest: Path, write: Callable[[Path], object], *, make_parents: bool = True) -> Path:
    """Write ``dest`` through a temp file in the same directory, then rename: never a half file.

    ``make_parents=False``: the directory must exist (a staging directory that an interrupted
    command removed meanwhile is not made again by a worker still writing into it)."""
    dest = Path(dest)
    if make_parents:
        dest.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=dest.suffix, dir=dest.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        os.chmod(tmp, 0o666 & ~umask())  # mkstemp makes it private; results are not
        os.replace(tmp, dest)
    except OSError as e:
        Path(tmp).unlink(missing_ok=True)
        if e.filename is None or e.filename == tmp:  # name the file being written, not its temporary name
            raise OSError(e.errno, e.strerror, str(dest)) from None
        raise
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return dest


def write_bytes(dest: Path, data: bytes) -> Path:
    """``dest`` holds ``data`` entirely, or is as it was (:func:`replace_file`); its directory must exist."""
    return replace_file(dest, lambda p: p.write_bytes(data), make_parents=False)
