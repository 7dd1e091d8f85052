"""Analysis of run results: linearisation and stability on the self-motion manifold
(:mod:`.linear`, :mod:`.modes`, :mod:`.stability`), the conditions of Section 3 along a run
(:mod:`.feasibility`, Eq. 32-38), the dynamic damping ellipsoid (:mod:`.ellipsoid`), the
energy and Lyapunov monitors (:mod:`.lyapunov`) and the muscle model read off the FMU
(:mod:`.muscle`, Figs. 2-3).

The functions take run results and FMUs and return python-control ``StateSpace`` objects,
plain dataclasses and arrays. :mod:`.linear` and :mod:`.stability` import python-control
(about a second): import them when needed.
"""
