"""Building the FMUs: Modelica source -> causal ODE -> C -> FMI 2.0 or FMI 3.0 FMU.

:func:`ensure_fmu` is the entry point (``reacharm build-fmu`` on the command line). The steps
are :mod:`.modelica_compile` (its modules: the pymoca front end with its workarounds,
block-triangular causalisation, casadi C code), :mod:`.fmu_spec` (the plain description handed from one step to the next) and
:mod:`.fmu_package` (compilation with the generic FMI layer, zip), which writes
modelDescription.xml with :mod:`.fmi2_description` or :mod:`.fmi3_description` (their shared
parts in :mod:`.fmu_description`).
"""

from .pipeline import MODELS, BuildError, ModelConfig, ensure_fmu, file_hash, fmu_path, recorded_fmu_hash

__all__ = ["MODELS", "BuildError", "ModelConfig", "ensure_fmu", "file_hash", "fmu_path", "recorded_fmu_hash"]
