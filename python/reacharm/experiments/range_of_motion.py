"""Whether a run stays in the human arm's range of motion and under its muscles' maximum forces.

The paper's arm has no joint limits and its muscles no maximum force, so a reach may end in a
posture or with forces no human arm can produce. The FMUs carry the human limits as
parameters (``thetaMin[3]``, ``thetaMax[3]`` in rad, ``Fmax[9]`` in N; sources in
docs/model.md, section "Range of motion"): :func:`of_run` reads them from the run's FMU, with
the run's overrides over the FMU's defaults, and scores the logged ``theta`` and ``F`` against
them (:func:`range_of_motion`). No limit is written down in Python.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Mapping

import numpy as np

__all__ = ["range_of_motion", "limits_of", "of_run", "JOINTS", "LIMIT_PARAMETERS"]

JOINTS = ("theta1", "theta2", "theta3")
"""The joints in the FMU's order: shoulder, elbow (relative), wrist (relative)."""

LIMIT_PARAMETERS = ("thetaMin", "thetaMax", "Fmax")
"""The FMU parameters (arrays) the metric reads."""


def range_of_motion(time, theta, F, theta_min, theta_max, f_max) -> dict:
    """Time outside and largest excursion beyond ``[theta_min, theta_max]`` per joint, and the
    largest ratio of a muscle force to its maximum ``f_max``.

    ``theta``: (samples, 3) joint angles in rad; ``F``: (samples, 9) muscle forces in N;
    ``theta_min``, ``theta_max`` (rad) and ``f_max`` (N) as the FMU's parameters. Each sample
    outside the range counts for the step to the next sample (the last one for the step before
    it), so a run outside from t = a to the end counts ``t_end - a``. Angles in the result are in
    degrees; the excursion is the distance to the nearer end of the range, 0 inside it.
    """
    time = np.asarray(time, dtype=float)
    theta = np.asarray(theta, dtype=float)
    F = np.asarray(F, dtype=float)
    lo, hi = np.asarray(theta_min, dtype=float), np.asarray(theta_max, dtype=float)
    f_max = np.asarray(f_max, dtype=float)
    step = np.diff(time, append=2 * time[-1] - time[-2]) if len(time) > 1 else np.zeros(len(time))
    excess = np.maximum(theta - hi, 0.0) + np.maximum(lo - theta, 0.0)  # (samples, 3), rad
    outside = excess > 0.0
    joints = {}
    for j, name in enumerate(JOINTS):
        joints[name] = {
            "range_min_deg": float(np.degrees(lo[j])), "range_max_deg": float(np.degrees(hi[j])),
            "angle_min_deg": float(np.degrees(theta[:, j].min())),
            "angle_max_deg": float(np.degrees(theta[:, j].max())),
            "time_outside_s": float(step[outside[:, j]].sum()),
            "max_excursion_deg": float(np.degrees(excess[:, j].max())),
        }
    worst = max(JOINTS, key=lambda n: joints[n]["max_excursion_deg"])
    ratio = F / f_max
    flat = int(np.argmax(ratio))
    sample, muscle = divmod(flat, F.shape[1])
    return {
        "outside": bool(outside.any()),
        "time_outside_s": float(step[outside.any(axis=1)].sum()),
        "max_excursion_deg": joints[worst]["max_excursion_deg"],
        "worst_joint": worst if outside.any() else None,
        "joints": joints,
        "max_force_ratio": float(ratio[sample, muscle]),
        "max_force_muscle": muscle + 1,  # 1-based, as the FMU's F[i]
        "max_force_muscle_Fmax_N": float(f_max[muscle]),
        "over_Fmax": bool(ratio[sample, muscle] > 1.0),
    }


@functools.lru_cache(maxsize=8)
def _fmu_defaults(path: str, mtime_ns: int) -> dict[str, float]:
    """The Real parameters of an FMU and their defaults (``mtime_ns``: a rebuilt FMU is read again)."""
    from ..engines.session import read_description, real_parameters

    return real_parameters(read_description(path))


def _array(values: Mapping[str, float], name: str, n: int) -> np.ndarray | None:
    names = [f"{name}[{i}]" for i in range(1, n + 1)]
    return np.array([values[k] for k in names]) if all(k in values for k in names) else None


def limits_of(fmu: str, overrides: Mapping[str, float]) -> dict[str, np.ndarray] | None:
    """``thetaMin``, ``thetaMax`` (rad) and ``Fmax`` (N) a run of ``fmu`` used: its ``overrides``
    over the FMU's defaults. None when the file is gone or does not declare them (an FMU built
    before the range of motion was a model parameter); ValueError naming the parameters when a
    range is empty or an Fmax is not positive."""
    if not fmu or not os.path.isfile(fmu):
        return None
    values = {**_fmu_defaults(str(fmu), os.stat(fmu).st_mtime_ns), **dict(overrides)}
    out = {"thetaMin": _array(values, "thetaMin", 3), "thetaMax": _array(values, "thetaMax", 3),
           "Fmax": _array(values, "Fmax", 9)}
    if any(v is None for v in out.values()):
        return None
    # until the FMU declares their ranges, say here which values make no range or no ratio
    bad = [f"thetaMin[{i + 1}] = {lo:g} > thetaMax[{i + 1}] = {hi:g}"
           for i, (lo, hi) in enumerate(zip(out["thetaMin"], out["thetaMax"])) if not lo <= hi]
    bad += [f"Fmax[{i + 1}] = {f:g} (expected > 0 N)" for i, f in enumerate(out["Fmax"]) if not f > 0]
    if bad:
        raise ValueError(f"{os.path.basename(fmu)}: range-of-motion parameters: {'; '.join(bad)}")
    return out


def of_run(result) -> dict | None:
    """:func:`range_of_motion` of a :class:`reacharm.engines.RunResult`, with the limits of its FMU
    and overrides (:func:`limits_of`); None when its FMU declares none."""
    limits = limits_of(result.fmu, result.parameters)
    if limits is None:
        return None
    return range_of_motion(result.time, result.theta, result.F, limits["thetaMin"], limits["thetaMax"],
                           limits["Fmax"])
