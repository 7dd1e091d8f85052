"""The contents of the run and ellipsoid files: their arrays, their two formats, and their reader.

The run files are numpy ``.npz`` archives (``numpy.load`` reads them; :func:`load_run`
returns named arrays): one array per signal under its FMU name (``x``: samples x 2,
:data:`RUN_ARRAYS`), ``time`` in float64, every other signal in float32, which keeps 7
significant digits: more than the 6 the CSV files kept, and more than the FMU's integration
tolerance (1e-6 relative) gives. The archive is stored, not deflated: deflate saves under a
third of the bytes of float data at 40 times the cost of writing them (10 ms against 0.3 ms
for a 5 s run, more than the metrics and the V monitor together). On request
(``file_format="csv"``: ``reacharm run --csv``, the scenario's ``outputs.file_format``) they
are gzip-compressed CSV instead (``.csv.gz``; ``pandas.read_csv`` and ``numpy.loadtxt`` read
them): time to 1e-9 s, every other value to 6 significant digits. The ellipsoid files follow
the run files' format. :func:`load_run` reads both formats, so results written before the
.npz files (and with ``--csv``) load as they are; each run's ``summary.json`` entry names its
files (``file``; ``csv`` in results written before). Every FMU output a run logged beyond the
standard signals is in the file too.

:func:`render_run` and :func:`render_ellipsoid` give a file's bytes (written atomically by
:mod:`reacharm.outputs.results`), :func:`load_run` reads either format back into named arrays.
"""

from __future__ import annotations

import csv
import gzip
import io
import zipfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..engines.result import scalar_names
from ..layout import FILE_FORMATS
from .atomic import write_bytes

__all__ = ["CSV_COLUMNS", "ELLIPSOID_COLUMNS", "RUN_ARRAYS", "ELLIPSOID_ARRAYS", "RUN_SUFFIX", "ELLIPSOID_SUFFIX",
           "CSV_RUN_SUFFIX", "CSV_ELLIPSOID_SUFFIX", "FILE_FORMATS", "suffixes", "render_run", "render_ellipsoid",
           "render_csv", "run_columns", "ellipsoid_rows", "write_ellipsoid_csv", "load_run"]

CSV_COLUMNS = (
    ["time", "x[1]", "x[2]", "v[1]", "v[2]"]
    + [f"theta[{i}]" for i in (1, 2, 3)] + [f"omega[{i}]" for i in (1, 2, 3)]
    + [f"abar[{i}]" for i in range(1, 10)] + [f"F[{i}]" for i in range(1, 10)]
    + ["E", "V"]
)
ELLIPSOID_COLUMNS = ("time", "x[1]", "x[2]", "D[1,1]", "D[1,2]", "D[2,2]", "major_Ns_per_m",
                     "minor_Ns_per_m", "angle_major_deg", "angle_to_shoulder_deg")
RUN_ARRAYS = {"time": (), "x": (2,), "v": (2,), "theta": (3,), "omega": (3,), "abar": (9,), "F": (9,), "E": (),
              "V": ()}
"""The arrays of a run file (.npz), in order, and the shape of one sample of each (the
signals of :data:`CSV_COLUMNS`); the FMU outputs a run logged besides follow."""
ELLIPSOID_ARRAYS = {"time": (), "x": (2,), "D": (2, 2), "major_Ns_per_m": (), "minor_Ns_per_m": (),
                    "angle_major_deg": (), "angle_to_shoulder_deg": ()}
"""The arrays of an ellipsoid file (.npz): :data:`ELLIPSOID_COLUMNS`, ``D`` whole."""

# ---------------------------------------------------------------------- file contents
_STANDARD = ("x", "v", "theta", "omega", "abar", "F")
RUN_SUFFIX = ".npz"
ELLIPSOID_SUFFIX = ".ellipsoid.npz"
CSV_RUN_SUFFIX = ".csv.gz"
CSV_ELLIPSOID_SUFFIX = ".ellipsoid.csv.gz"
_SUFFIXES = {"npz": (RUN_SUFFIX, ELLIPSOID_SUFFIX), "csv": (CSV_RUN_SUFFIX, CSV_ELLIPSOID_SUFFIX)}


def suffixes(file_format: str) -> tuple[str, str]:
    """The (run file, ellipsoid file) suffixes of ``file_format`` (:data:`FILE_FORMATS`: "npz", "csv")."""
    try:
        return _SUFFIXES[file_format]
    except (KeyError, TypeError):
        raise ValueError(f"file_format: expected one of {', '.join(FILE_FORMATS)}, got {file_format!r}") from None


_EPOCH = (1980, 1, 1, 0, 0, 0)  # zip's earliest date: the same bytes for the same data, whenever written


def _npz(arrays: dict[str, np.ndarray]) -> bytes:
    """A stored (not deflated) .npz of ``arrays``, as ``numpy.savez`` writes it but with fixed
    member dates: the same bytes for the same data, whichever worker wrote it."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as z:
        for name, a in arrays.items():
            member = io.BytesIO()
            np.lib.format.write_array(member, np.ascontiguousarray(a), allow_pickle=False)
            info = zipfile.ZipInfo(name + ".npy", date_time=_EPOCH)
            info.external_attr = 0o644 << 16
            z.writestr(info, member.getbuffer())
    return buf.getvalue()


def _gzip_csv(columns: Sequence[str], data: np.ndarray) -> bytes:
    """CSV of ``data`` under ``columns``, gzip-compressed with a fixed header (the same bytes
    for the same data, whichever worker wrote it): the first column to 1e-9, the rest to 6
    significant digits. zlib level 5: level 6's size (0.1 % more) at half its time."""
    buf = io.BytesIO()
    fmt = ["%.9g"] + ["%.6g"] * (data.shape[1] - 1)
    header = ",".join(f'"{c}"' if "," in c else c for c in columns)  # D[1,2]: quoted, as CSV wants
    np.savetxt(buf, data, delimiter=",", header=header, comments="", fmt=fmt)
    return gzip.compress(buf.getvalue(), compresslevel=5, mtime=0)


def _extra(result, outputs: Sequence[str]) -> list[str]:
    return [name for name in dict.fromkeys(outputs) if name in result.signals and name not in _STANDARD + ("E",)]


def run_columns(result, outputs: Sequence[str] = ()) -> list[str]:
    """The columns of a run file: :data:`CSV_COLUMNS`, then the FMU ``outputs`` the user asked to log."""
    return list(CSV_COLUMNS) + [c for name in _extra(result, outputs)
                                for c in scalar_names(name, result.signals[name].shape[1:])]


def render_run(result, mon: dict | None, outputs: Sequence[str] = (), file_format: str = "npz") -> bytes:
    """The run file in ``file_format``: in a .npz the arrays of :data:`RUN_ARRAYS`, then the FMU
    ``outputs`` the user asked to log, by name; in CSV :func:`render_csv`. V is NaN without the
    Lyapunov monitor."""
    if suffixes(file_format) == _SUFFIXES["csv"]:
        return render_csv(result, mon, outputs)
    f32 = np.float32
    arrays = {"time": np.asarray(result.time, dtype=np.float64)}
    arrays.update((name, np.asarray(result.signals[name], dtype=f32)) for name in _STANDARD)
    arrays["E"] = np.asarray(result.E, dtype=f32)
    arrays["V"] = np.asarray(mon["V"], dtype=f32) if mon is not None else np.full(len(result.time), np.nan, f32)
    arrays.update((name, np.asarray(result.signals[name], dtype=f32)) for name in _extra(result, outputs))
    return _npz(arrays)


def render_csv(result, mon: dict | None, outputs: Sequence[str] = ()) -> bytes:
    """The run file (:func:`run_columns`): gzip-compressed CSV; V is NaN without the Lyapunov monitor."""
    nan = np.full(len(result.time), np.nan)
    V = mon["V"] if mon is not None else nan
    extra = [result.signals[name].reshape(len(result.time), -1) for name in _extra(result, outputs)]
    data = np.column_stack([result.time, result.x, result.v, result.theta, result.omega,
                            result.abar, result.F, result.E, V, *extra])
    return _gzip_csv(run_columns(result, outputs), data)


def ellipsoid_rows(ell: dict[str, np.ndarray]) -> np.ndarray:
    """The ellipsoid file's table (:data:`ELLIPSOID_COLUMNS`) of ``ellipsoid.along_run``'s result."""
    D = ell["D"]
    return np.column_stack([ell["time"], ell["x"], D[:, 0, 0], D[:, 0, 1], D[:, 1, 1], ell["major"],
                            ell["minor"], np.degrees(ell["angle_rad"]), ell["angle_to_shoulder_deg"]])


def render_ellipsoid(ell: dict[str, np.ndarray], file_format: str = "npz") -> bytes:
    """The ellipsoid file of ``ellipsoid.along_run``'s result in ``file_format``: the arrays of
    :data:`ELLIPSOID_ARRAYS` (.npz, float32 but time), or the gzip CSV of :data:`ELLIPSOID_COLUMNS`."""
    if suffixes(file_format) == _SUFFIXES["csv"]:
        return _gzip_csv(ELLIPSOID_COLUMNS, ellipsoid_rows(ell))
    f32 = np.float32
    return _npz({"time": np.asarray(ell["time"], dtype=np.float64), "x": np.asarray(ell["x"], dtype=f32),
                 "D": np.asarray(ell["D"], dtype=f32), "major_Ns_per_m": np.asarray(ell["major"], dtype=f32),
                 "minor_Ns_per_m": np.asarray(ell["minor"], dtype=f32),
                 "angle_major_deg": np.degrees(ell["angle_rad"]).astype(f32),
                 "angle_to_shoulder_deg": np.asarray(ell["angle_to_shoulder_deg"], dtype=f32)})


def write_ellipsoid_csv(path, ell: dict[str, np.ndarray]) -> Path:
    """Axis lengths and orientation over time (:data:`ELLIPSOID_COLUMNS`) to ``path`` (gzip CSV)."""
    return write_bytes(Path(path), _gzip_csv(ELLIPSOID_COLUMNS, ellipsoid_rows(ell)))


def load_run(path) -> dict[str, np.ndarray]:
    """A run file (or an ellipsoid file), .npz or gzip CSV, as ``{name: array}`` in float64:
    each scalar under the FMU's name (``x[1]``, ``D[1,2]``) and the whole arrays under the
    base name (``x``: samples x 2, ``D``: samples x 2 x 2)."""
    path = Path(path)
    if path.suffix == ".npz":
        return _load_npz(path)
    with gzip.open(path, "rt") if path.suffix == ".gz" else path.open() as f:
        columns = next(csv.reader([f.readline()]))
        data = np.loadtxt(f, delimiter=",", ndmin=2)
    return _named(columns, data)


def _load_npz(path: Path) -> dict[str, np.ndarray]:
    """A .npz run or ellipsoid file as :func:`load_run` returns a CSV one: its arrays as the
    columns they would be (``x`` as ``x[1]``, ``x[2]``), in the file's order, then named."""
    columns, data = [], []
    if path.is_file() and not zipfile.is_zipfile(path):  # numpy would try it as a pickle
        raise ValueError(f"{path}: not a readable run file (.npz): truncated or not a numpy archive")
    try:
        with np.load(path, allow_pickle=False) as z:
            for name in z.files:
                a = z[name].astype(np.float64)
                columns += [name] if a.ndim == 1 else scalar_names(name, a.shape[1:])
                data.append(a.reshape(len(a), -1))
        return _named(columns, np.concatenate(data, axis=1) if data else np.empty((0, 0)))
    except (zipfile.BadZipFile, EOFError, TypeError, ValueError) as e:  # cut short, not an archive, odd arrays
        raise ValueError(f"{path}: not a readable run file (.npz): {e}") from None


def _named(columns: Sequence[str], data: np.ndarray) -> dict[str, np.ndarray]:
    """The columns of ``data`` by name, plus each array of indexed columns under its base name."""
    out = {c: data[:, i] for i, c in enumerate(columns)}
    groups: dict[str, list[int]] = {}
    for i, c in enumerate(columns):
        if "[" in c:
            groups.setdefault(c.split("[")[0], []).append(i)
    for name, idx in groups.items():
        names = [columns[i] for i in idx]
        shape = _shape_of(names)
        if len(idx) == int(np.prod(shape)):
            out.setdefault(name, data[:, idx].reshape((len(data),) + shape))
            continue
        # a symmetric matrix stored once per pair (the ellipsoid file's D[1,1], D[1,2], D[2,2])
        full = np.full((len(data),) + shape, np.nan)
        for i, n in zip(idx, names):
            at = tuple(int(k) - 1 for k in n[n.index("[") + 1:-1].split(","))
            full[(slice(None),) + at] = data[:, i]
            if len(at) == 2:
                full[:, at[1], at[0]] = np.where(np.isnan(full[:, at[1], at[0]]), data[:, i], full[:, at[1], at[0]])
        out.setdefault(name, full)
    return out


def _shape_of(names: Sequence[str]) -> tuple[int, ...]:
    dims = [tuple(int(k) for k in n[n.index("[") + 1:-1].split(",")) for n in names]
    return tuple(max(d[j] for d in dims) for j in range(len(dims[0])))
