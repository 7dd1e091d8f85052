"""Controllers in Python: the task-space controller of the paper (Eq. 14, Eq. 43).

The package is ``controllers`` rather than ``control`` so that it never shadows
python-control.
"""

from .taskspace import DEFAULT_K, DEFAULT_KE, Gains, TaskSpaceController

__all__ = ["TaskSpaceController", "Gains", "DEFAULT_K", "DEFAULT_KE"]
