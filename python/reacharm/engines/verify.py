"""An FMU's binary, made safe to load: one verified, unpacked copy per FMU content.

fmpy unpacks an FMU into a fresh temporary folder per process (a process killed with
SIGKILL leaves it there for good), and a damaged shared library (a truncated ``.so`` in a
valid zip) kills the process that loads it with SIGBUS, without a word. Instead:

- :func:`unpacked` unpacks each FMU content (the SHA-256 of the file) once, into
  ``<temp dir>/reacharm-fmus-<uid>/<hash>/``, and every process reuses that folder.
  Concurrent workers unpack into a private name and rename it into place (atomic: the
  folder is complete or absent); entries unused for :data:`STALE_DAYS` days and private
  folders of processes that are gone are removed.
- :func:`probe` loads, instantiates and initialises the binary once per content in a short
  child process (:mod:`.load_probe`), so a binary that crashes takes down the child, not
  the command; a marker file in the folder records the success.
- :func:`check_stamp` refuses a built FMU whose build stamp records another content hash.

:func:`load_ready` is all three: what :class:`~reacharm.engines.session.FmuSession` and
:class:`~reacharm.engines.modelexchange.ModelExchange` load binaries from.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

from ..compiler import file_hash as content_hash
from .errors import FmuError

__all__ = ["content_hash", "cache_root", "unpacked", "probe", "check_stamp", "load_ready", "process_alive", "STALE_DAYS"]

STALE_DAYS = 7
PROBE_TIMEOUT_S = 120
_PROBED = ".reacharm-probed"
_PRIVATE = re.compile(r"^\.([0-9a-f]{64})\.tmp-(\d+)-")


def cache_root() -> Path:
    """Where the unpacked FMUs live: one folder per user in the temporary directory."""
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    return Path(tempfile.gettempdir()) / f"reacharm-fmus-{uid}"


def process_alive(pid: int) -> bool:
    """Whether process ``pid`` still runs (the owner of a private folder or staging directory)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def _clean(root: Path) -> None:
    """Remove private unpack folders of processes that are gone and entries unused for STALE_DAYS."""
    cutoff = time.time() - STALE_DAYS * 86400
    try:
        entries = list(root.iterdir())
    except OSError:
        return
    for entry in entries:
        m = _PRIVATE.match(entry.name)
        try:
            if m and not process_alive(int(m.group(2))):
                shutil.rmtree(entry, ignore_errors=True)
            elif not m and entry.is_dir() and entry.stat().st_mtime < cutoff:
                _discard(entry)
        except OSError:
            continue


def _complete(path: Path, folder: Path) -> bool:
    """Whether every file of the FMU archive is in ``folder``."""
    try:
        with zipfile.ZipFile(path) as z:
            return all((folder / n).exists() for n in z.namelist())
    except (OSError, zipfile.BadZipFile):
        return False


def _discard(folder: Path) -> None:
    """Remove ``folder``: renamed to a private name first, so no process finds it half removed."""
    gone = folder.with_name(f".{folder.name}.tmp-{os.getpid()}-gone")
    try:
        os.rename(folder, gone)
    except OSError:
        return  # another process moved it first
    shutil.rmtree(gone, ignore_errors=True)


def unpacked(path: Path, digest: str | None = None) -> Path:
    """The folder holding the unpacked content of the FMU ``path`` (unpacked now if absent).

    :class:`FmuError` names the FMU, the folder and why when it cannot be unpacked (a full
    disk, a file-size limit, a broken zip).
    """
    path = Path(path)
    digest = digest or content_hash(path)
    root = cache_root()
    final = root / digest
    try:
        root.mkdir(mode=0o700, parents=True, exist_ok=True)
    except OSError as e:
        raise FmuError(f"{path}: cannot unpack the FMU: cannot create {root}: {e.strerror or e}") from None
    _clean(root)
    if final.is_dir():
        if _complete(path, final):
            try:
                os.utime(final)  # in use: not stale
            except OSError:
                pass
            return final
        _discard(final)  # files deleted under it (a temp-directory cleaner): unpack again
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{digest}.tmp-{os.getpid()}-", dir=root))
        try:
            with zipfile.ZipFile(path) as z:
                z.extractall(tmp)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
    except OSError as e:
        raise FmuError(f"{path}: cannot unpack the FMU into the temporary folder {root}: "
                       f"{e.strerror or e}{f' ({e.filename})' if e.filename else ''}") from None
    except (zipfile.BadZipFile, ValueError) as e:
        raise FmuError(f"{path}: not a readable FMU archive: {e}") from None
    try:
        os.rename(tmp, final)
    except OSError as e:
        shutil.rmtree(tmp, ignore_errors=True)
        if not final.is_dir():  # else another process put the same content there first
            raise FmuError(f"{path}: cannot unpack the FMU into {final}: {e.strerror or e}") from None
    return final


def _binary(md, unzipdir: Path) -> str:
    ident = (md.coSimulation or md.modelExchange).modelIdentifier
    found = sorted((unzipdir / "binaries").glob(f"*/{ident}.*"))
    return found[0].relative_to(unzipdir).as_posix() if found else f"binaries/*/{ident}"


def probe(path: Path, md, unzipdir: Path) -> None:
    """Load, instantiate and initialise the FMU's binary in a child process, once per content.

    :class:`FmuError` when the child dies of a signal (a damaged binary), reports an error,
    or hangs beyond :data:`PROBE_TIMEOUT_S`.
    """
    marker = unzipdir / _PROBED
    if marker.is_file():
        return
    spec = {"guid": md.guid, "fmi": 3 if str(md.fmiVersion).startswith("3") else 2,
            "cs": md.coSimulation.modelIdentifier if md.coSimulation else None,
            "me": md.modelExchange.modelIdentifier if md.modelExchange else None}
    child = Path(__file__).with_name("load_probe.py")
    try:
        proc = subprocess.run([sys.executable, str(child), str(unzipdir), json.dumps(spec)],
                              capture_output=True, text=True, timeout=PROBE_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        raise FmuError(f"{path}: loading its binary {_binary(md, unzipdir)} did not finish "
                       f"within {PROBE_TIMEOUT_S} s") from None
    if proc.returncode < 0:
        try:
            name = signal.Signals(-proc.returncode).name
        except ValueError:
            name = f"signal {-proc.returncode}"
        raise FmuError(f"{path}: its binary {_binary(md, unzipdir)} crashed the process that loaded it "
                       f"({name}): the FMU is damaged; rebuild it (`reacharm build-fmu --force`) or replace it")
    if proc.returncode != 0:
        why = (proc.stderr.strip().splitlines() or [f"exit status {proc.returncode}"])[-1]
        raise FmuError(f"{path}: cannot load or instantiate the FMU: {why}")
    try:  # a marker that cannot be written only means probing again next time
        fd, tmp = tempfile.mkstemp(prefix=".probed-", dir=unzipdir)
        os.close(fd)
        os.replace(tmp, marker)
    except OSError:
        pass


def check_stamp(path: Path, digest: str) -> None:
    """:class:`FmuError` when a build stamp beside ``path`` records another content hash."""
    from ..compiler import recorded_fmu_hash

    recorded = recorded_fmu_hash(path)
    if recorded is not None and recorded != digest:
        raise FmuError(f"{path}: the file does not match the hash its build stamp {path.with_suffix('.stamp').name} "
                       "records (damaged or replaced since it was built); rebuild it with `reacharm build-fmu`")


def load_ready(path: Path, md) -> Path:
    """The verified, unpacked folder of the FMU ``path`` (model description ``md``), safe to load."""
    path = Path(path)
    try:
        digest = content_hash(path)
    except OSError as e:
        raise FmuError(f"{path}: cannot read the FMU: {e.strerror or e}") from None
    check_stamp(path, digest)
    folder = unpacked(path, digest)
    probe(path, md, folder)
    return folder
