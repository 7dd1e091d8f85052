"""Typed records of what a run gave: its :class:`Metrics` and its :class:`LyapunovSummary`.

In the manner of python-control's ``TimeResponseData``: frozen dataclasses with named,
documented fields, each name ending in its unit (``_m`` metres, ``_s`` seconds, ``_mps``
m/s, ``_N`` newtons, ``_J`` joules, ``_deg`` degrees, ``_Ns_per_m`` N s/m; none: a ratio, a
count or a flag). A field that is ``None`` is a value the run could not give ("not settled
within t_end", no ellipsoid logged); the definitions are those of ``docs/model.md`` and of
the ``notes`` of every ``summary.json``.

``to_dict()`` is the record's block of ``summary.json`` exactly (the same keys, in the same
order) and ``from_dict()`` reads it back, so :func:`reacharm.run` and
:func:`reacharm.load_results` give the same types. The check outcomes are
:class:`~reacharm.experiments.checks.CheckOutcome` and
:class:`~reacharm.experiments.checks.ComparisonOutcome`, beside the checks that make them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar

__all__ = ["Record", "PerAxis", "PerSide", "AtInstants", "EnergyMonotone", "Humanlike", "EllipsoidShape",
           "JointRange", "RangeOfMotion", "Metrics", "LyapunovSummary"]


class Record:
    """``to_dict`` / ``from_dict`` by the dataclass's fields, in their order.

    ``_parts`` names the fields that are records themselves, ``_maps`` those that map names to
    records; ``_omitted`` the fields left out of the dict when they are None, and ``_optional``
    those a dict may lack (read as None: a summary.json written before the field existed).
    """

    _parts: ClassVar[Mapping[str, type]] = {}
    _maps: ClassVar[Mapping[str, type]] = {}
    _omitted: ClassVar[tuple[str, ...]] = ()
    _optional: ClassVar[tuple[str, ...]] = ()

    def to_dict(self) -> dict:
        """The record as plain data: the block of ``summary.json`` it was made from."""
        out = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if value is None:
                if f.name not in self._omitted:
                    out[f.name] = None
            elif f.name in self._parts:
                out[f.name] = value.to_dict()
            elif f.name in self._maps:
                out[f.name] = {k: v.to_dict() for k, v in value.items()}
            else:
                out[f.name] = value
        return out

    @classmethod
    def from_dict(cls, d: Mapping):
        """The record of a block of ``summary.json`` (:meth:`to_dict` read back); KeyError names a
        missing field."""
        kwargs = {}
        for f in dataclasses.fields(cls):
            if f.name not in d:
                if f.name in cls._omitted or f.name in cls._optional:
                    kwargs[f.name] = None
                    continue
                raise KeyError(f"{cls.__name__}: no {f.name!r}")
            value = d[f.name]
            if value is not None and f.name in cls._parts:
                value = cls._parts[f.name].from_dict(value)
            elif value is not None and f.name in cls._maps:
                value = {k: cls._maps[f.name].from_dict(v) for k, v in value.items()}
            kwargs[f.name] = value
        return cls(**kwargs)


@dataclass(frozen=True)
class PerAxis(Record):
    """One value for each coordinate of the end point: ``x`` and ``y`` (the unit is the field's
    that holds it)."""

    x: object
    y: object


@dataclass(frozen=True)
class PerSide(Record):
    """One value for each side of the straight line start-target: ``left`` (counter-clockwise
    from the reach direction) and ``right``."""

    left: float
    right: float


@dataclass(frozen=True)
class AtInstants(Record):
    """A value at the ``start``, at peak speed (``at_peak_speed``) and at the ``end`` of a run."""

    start: float
    at_peak_speed: float
    end: float


@dataclass(frozen=True)
class EnergyMonotone(Record):
    """Whether E of Eq. (19) never increases over a communication step where no input saturates.

    Attributes:
        value: True (it never does, up to the tolerance), False, or None when every step has a
            saturated input (nothing to check, which is not a pass).
        max_increase_J: the largest increase of E over a checked step (J).
        tolerance_J: increases up to this count as numerical noise (J).
        tolerance_rule: the tolerance in words (a fraction of E(0)).
        intervals_checked: the steps checked (no saturated input at either end).
        intervals_total: all steps of the run.
        E0_J: E at t = 0 (J).
    """

    value: bool | None
    max_increase_J: float
    tolerance_J: float
    tolerance_rule: str
    intervals_checked: int
    intervals_total: int
    E0_J: float


@dataclass(frozen=True)
class Humanlike(Record):
    """How human-like the reach is, over [0, T] with T its movement time (``rule`` says how).

    Attributes:
        movement_time_s: T, the speed settling time, or t_end if |v| never settles (s).
        min_jerk_speed_error: RMS of |v| minus the minimum-jerk speed of the same distance and
            T, over the latter's peak (0: the minimum-jerk profile; None: no movement).
        path_length_ratio: path length over the distance to the target (1: straight).
        peak_time_ratio: time of peak speed over T (0.5 for the minimum-jerk reach).
        rule: the definitions in words.
    """

    movement_time_s: float
    min_jerk_speed_error: float | None
    path_length_ratio: float | None
    peak_time_ratio: float | None
    rule: str


@dataclass(frozen=True)
class EllipsoidShape(Record):
    """Shape and orientation of the damping ellipse of Eq. (41) during a reach (Section 5).

    Attributes:
        minor_to_target_deg: median angle of the minor axis to the line to the target (deg).
        major_to_shoulder_deg: median angle of the major axis to the line to the shoulder (deg).
        axis_ratio: median ratio major/minor.
        major_Ns_per_m: the major semi-axis at the start, at peak speed and at the end (N s/m).
        rule: which samples the medians take (while the end point moves).
    """

    _parts = {"major_Ns_per_m": AtInstants}

    minor_to_target_deg: float
    major_to_shoulder_deg: float
    axis_ratio: float
    major_Ns_per_m: AtInstants
    rule: str


@dataclass(frozen=True)
class JointRange(Record):
    """One joint against the human range of motion (all angles in degrees).

    Attributes:
        range_min_deg, range_max_deg: the range, the FMU's thetaMin and thetaMax.
        angle_min_deg, angle_max_deg: the smallest and largest angle of the run.
        time_outside_s: how long the joint was outside the range (s).
        max_excursion_deg: the largest distance outside the range (0 inside it).
    """

    range_min_deg: float
    range_max_deg: float
    angle_min_deg: float
    angle_max_deg: float
    time_outside_s: float
    max_excursion_deg: float


@dataclass(frozen=True)
class RangeOfMotion(Record):
    """Whether a run stays in the human arm's range of motion and under its maximum muscle forces
    (:mod:`reacharm.experiments.range_of_motion`; the paper's arm has neither limit).

    Attributes:
        outside: whether some joint left its range.
        time_outside_s: how long at least one joint was outside (s).
        max_excursion_deg: the largest excursion of any joint (deg), of ``worst_joint``.
        worst_joint: ``"theta1"``, ``"theta2"`` or ``"theta3"``; None when no joint left its range.
        joints: each joint's :class:`JointRange`, by name.
        max_force_ratio: the largest F_i / Fmax_i over muscles and samples.
        max_force_muscle: the muscle it was (1-based, as the FMU's ``F[i]``).
        max_force_muscle_Fmax_N: that muscle's Fmax (N).
        over_Fmax: whether some force exceeded its Fmax.
    """

    _maps = {"joints": JointRange}

    outside: bool
    time_outside_s: float
    max_excursion_deg: float
    worst_joint: str | None
    joints: Mapping[str, JointRange]
    max_force_ratio: float
    max_force_muscle: int
    max_force_muscle_Fmax_N: float
    over_Fmax: bool


@dataclass(frozen=True)
class Metrics(Record):
    """The summary metrics of one reach (:func:`reacharm.experiments.metrics.reach_metrics`),
    the ``metrics`` block of a run in ``summary.json``.

    Attributes:
        final_error_m: |x - x_d| at the last sample (m).
        settling_time_s: per coordinate, the last exit from its band around the target (s);
            None: not settled within t_end.
        settling_band_m: per coordinate, the band's half-width, max(2 % of |x_d - x(0)|, 1 mm) (m).
        settling_band_rule: per coordinate, the band's rule in words.
        speed_settling_time_s: the last time |v| exceeds 2 % of its peak (s); None: not settled.
        speed_settling_threshold_mps: that 2 % of the peak speed (m/s).
        speed_peaks: local maxima of |v| with a prominence of at least 5 % of the peak speed.
        overshoot_m: the largest travel past the target along the reach direction (m).
        peak_speed_mps: the largest |v| (m/s).
        max_path_deviation_m: the largest distance from the straight line start-target (m).
        path_deviation_m: that distance per side of the line (m).
        max_force_N: the largest muscle force over all muscles and samples (N).
        energy_monotone: whether E (Eq. 19) never increases while no input saturates.
        saturated_fraction: the fraction of samples with a saturated input.
        final_wrist_angle_deg: the wrist angle theta3 at the last sample (deg); None when the
            joint angles were not given (left out of :meth:`to_dict`).
        humanlike: the minimum-jerk comparison, path length and peak-time ratios.
        ellipsoid: the damping ellipse's shape while moving; None when the run did not log D
            (left out of :meth:`to_dict`).
        range_of_motion: the human range of motion and maximum forces; None when the run's FMU
            declares no limits.
    """

    _parts = {"settling_time_s": PerAxis, "settling_band_m": PerAxis, "settling_band_rule": PerAxis,
              "path_deviation_m": PerSide, "energy_monotone": EnergyMonotone, "humanlike": Humanlike,
              "ellipsoid": EllipsoidShape, "range_of_motion": RangeOfMotion}
    _omitted = ("final_wrist_angle_deg", "ellipsoid")
    _optional = ("humanlike", "range_of_motion")

    final_error_m: float
    settling_time_s: PerAxis
    settling_band_m: PerAxis
    settling_band_rule: PerAxis
    speed_settling_time_s: float | None
    speed_settling_threshold_mps: float
    speed_peaks: int
    overshoot_m: float
    peak_speed_mps: float
    max_path_deviation_m: float
    path_deviation_m: PerSide
    max_force_N: float
    energy_monotone: EnergyMonotone
    saturated_fraction: float
    final_wrist_angle_deg: float | None = None
    humanlike: Humanlike | None = None
    ellipsoid: EllipsoidShape | None = None
    range_of_motion: RangeOfMotion | None = None

    def value(self, name: str):
        """A metric by its comparable name (:data:`reacharm.experiments.checks.COMPARABLE_METRICS`
        and the checks' metrics): a field (``overshoot_m``), a part of one (``settling_time_x``,
        ``path_deviation_left_m``, ``humanlike_path_length_ratio``, ``ellipsoid_axis_ratio``,
        ``ellipsoid_major_at_peak_speed_Ns_per_m``) or derived (``final_wrist_angle_abs_deg``,
        ``ellipsoid_growth_to_peak_speed``: the major semi-axis at peak speed over that at the
        start). None where the run has no such value; KeyError for a name that is none of these.
        """
        if name in ("settling_time_x", "settling_time_y"):
            return getattr(self.settling_time_s, name[-1])
        if name in ("path_deviation_left_m", "path_deviation_right_m"):
            return getattr(self.path_deviation_m, name.split("_")[2])
        if name == "final_wrist_angle_abs_deg":
            return None if self.final_wrist_angle_deg is None else abs(self.final_wrist_angle_deg)
        if name.startswith("humanlike_"):
            return None if self.humanlike is None else getattr(self.humanlike, name[len("humanlike_"):])
        if name.startswith("ellipsoid_"):
            e, key = self.ellipsoid, name[len("ellipsoid_"):]
            if e is None:
                return None
            if key == "major_at_peak_speed_Ns_per_m":
                return e.major_Ns_per_m.at_peak_speed
            if key == "growth_to_peak_speed":
                return e.major_Ns_per_m.at_peak_speed / e.major_Ns_per_m.start
            return getattr(e, key)
        if name in self.__dataclass_fields__ and name not in self._parts:
            return getattr(self, name)
        raise KeyError(f"no metric {name!r}")


@dataclass(frozen=True)
class LyapunovSummary(Record):
    """E(t) and V(t) of a run summarised (Section 3; :func:`reacharm.analysis.lyapunov.along_run`),
    the ``lyapunov`` entry of a run in ``summary.json``.

    Attributes:
        beta: the beta of V = E + beta k dx' J H theta_dot (Eq. 29).
        beta_rule: how beta was chosen (Eq. 33, 34), or "given".
        max_lambda_JHJt_kg_m2: the largest eigenvalue of J H J' over the run (kg m^2).
        min_eig_I_minus_beta2_k_JHJt: the smallest eigenvalue of I - beta^2 k J H J' met (Eq. 33:
            positive where V is positive definite).
        energy_monotone: E never increases while no input saturates (as in :class:`Metrics`).
        E0_J, E_end_J: E at the start and at the end (J).
        V_positive: whether V > 0 at every sample.
        V_max_increase_J: the largest increase of V between samples (J).
        gamma_per_s: the largest gamma with V(t) <= V(0) exp(-gamma t) for all logged t (Eq. 38;
            1/s); None when V is not positive throughout.
        gamma_rule: that definition in words.
    """

    _parts = {"energy_monotone": EnergyMonotone}

    beta: float
    beta_rule: str
    max_lambda_JHJt_kg_m2: float
    min_eig_I_minus_beta2_k_JHJt: float
    energy_monotone: EnergyMonotone
    E0_J: float
    E_end_J: float
    V_positive: bool
    V_max_increase_J: float
    gamma_per_s: float | None
    gamma_rule: str
