"""Modelica -> causal ODE -> C: the front half of the FMU build, one module per job.

1. :mod:`.frontend`: pymoca parses and flattens the Modelica package into a residual model
   ``F(x, der(x), z, u, p) = 0`` (CasADi expressions); every workaround for pymoca 0.12 is
   there (:func:`flatten`).
2. :mod:`.causal`: the residual is made an explicit ODE with outputs by block-triangular
   causalisation, and dependent parameters are substituted (:func:`causalise`, giving a
   :class:`CausalModel`).
3. :mod:`.codegen`: casadi's ``CodeGenerator`` writes it as dependency-free C with a glue
   file for ``fmu/src/model_interface.h`` (:func:`generate_c`), and :func:`to_spec`
   describes it for the packager (:mod:`reacharm.compiler.fmu_package`).

Each step imports only the ones before it. A source the steps cannot compile raises
:class:`ModelicaError`, whose message says where and why. The build's fingerprint
(:mod:`reacharm.compiler.pipeline`) hashes every module of this package.
"""

from .causal import CausalModel, causalise
from .codegen import generate_c, to_spec
from .frontend import ModelicaError, flatten

__all__ = ["CausalModel", "ModelicaError", "causalise", "flatten", "generate_c", "to_spec"]
