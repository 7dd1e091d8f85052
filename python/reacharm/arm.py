"""The arm's sizes every layer shares: a leaf module (it imports nothing of the package).

They are the array dimensions of the Modelica model (``modelica/ReachingArm``: 9 muscles,
Table 2); the controller, the engines, the analysis and the scenario schema all size their
vectors by them; an FMU without the variables ``abar[1..9]`` these names imply is refused
when an engine opens it (:class:`reacharm.engines.session.FmuSession`, ``needed``).
"""

__all__ = ["N_MUSCLES"]

N_MUSCLES = 9
