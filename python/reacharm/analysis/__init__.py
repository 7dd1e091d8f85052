"""Analysis of run results: linearisation and stability on the self-motion manifold
(:mod:`.linear`, :mod:`.stability`), the dynamic damping ellipsoid (:mod:`.ellipsoid`) and
the energy and Lyapunov monitors (:mod:`.lyapunov`).

The functions take run results and FMUs and return python-control ``StateSpace`` objects,
plain dataclasses and arrays. :mod:`.linear` and :mod:`.stability` import python-control
(about a second): import them when needed.
"""
