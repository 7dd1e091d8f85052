"""The one JSON encoding of reacharm's result files: numpy types to plain JSON, non-finite to null,
typed records (:class:`~reacharm.experiments.records.Metrics`, the check outcomes) as their
``to_dict()``."""

from __future__ import annotations

import json
import math

import numpy as np

__all__ = ["jsonable", "dumps"]


def jsonable(obj, *, digits: int | None = 12, private: bool = False):
    """``obj`` with numpy scalars and arrays turned into plain numbers and lists, and objects with
    a ``to_dict()`` method (the typed records of a run) into that dict.

    Floats are rounded to ``digits`` significant decimals after the point (None: kept as
    they are); non-finite floats become None. Keys starting with ``_`` are dropped unless
    ``private``.
    """
    if hasattr(obj, "to_dict") and not isinstance(obj, type):
        obj = obj.to_dict()
    if isinstance(obj, dict):
        return {str(k): jsonable(v, digits=digits, private=private) for k, v in obj.items()
                if private or not str(k).startswith("_")}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v, digits=digits, private=private) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist(), digits=digits, private=private)
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        if not math.isfinite(v):
            return None
        return round(v, digits) if digits is not None else v
    return obj


def dumps(obj, *, digits: int | None = 12, plain: bool = False) -> str:
    """Indented JSON text of :func:`jsonable` ``(obj)``, with a final newline; ``plain``: ``obj``
    is what :func:`jsonable` returns already (a summary), written as it is."""
    return json.dumps(obj if plain else jsonable(obj, digits=digits), indent=2) + "\n"
