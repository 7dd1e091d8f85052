"""Building the FMUs: Modelica source -> causal ODE -> C -> FMI 2.0 FMU.

:func:`ensure_fmu` is the entry point (``reacharm build-fmu`` on the command line). The steps
are :mod:`.modelica_compile` (pymoca front end, block-triangular causalisation, casadi C
code), :mod:`.fmu_spec` (the plain description handed from one step to the next) and
:mod:`.fmu_package` (modelDescription.xml, compilation with the generic FMI layer, zip).
"""

from .pipeline import MODELS, BuildError, ModelConfig, ensure_fmu, file_hash, fmu_path, recorded_fmu_hash

__all__ = ["MODELS", "BuildError", "ModelConfig", "ensure_fmu", "file_hash", "fmu_path", "recorded_fmu_hash"]
