"""Build a model of tests/fmi_layer/LayerTests into an FMU through the real pipeline."""

from __future__ import annotations

import hashlib
import zipfile
from pathlib import Path

from reacharm.compiler import fmu_package, modelica_compile

MODELICA_DIR = Path(__file__).resolve().parent


def build_test_fmu(model: str, out_dir: Path, description: str = "FMI layer test model", fmi: int = 2) -> Path:
    """``LayerTests.<model>`` -> ``out_dir/<model>.fmu`` (pymoca, causalise, casadi C, layer) of
    FMI version ``fmi``."""
    name = f"LayerTests.{model}"
    flat, tree = modelica_compile.flatten(MODELICA_DIR, name)
    causal = modelica_compile.causalise(flat, tree, name)
    source = hashlib.sha256((MODELICA_DIR / "LayerTests" / f"{model}.mo").read_bytes()).hexdigest()
    sources, guid = modelica_compile.generate_c(causal, model, out_dir / "generated", source)
    spec = modelica_compile.to_spec(causal, model, description, sources, guid)
    return fmu_package.build_fmu(spec, out_dir / f"{model}.fmu", build_dir=out_dir / "work", fmi=fmi)


def unzip(fmu: Path) -> str:
    """The FMU unzipped next to it, for fmpy's FMU2Slave / FMU2Model / FMU3Slave / FMU3Model."""
    target = fmu.with_suffix(".unzipped")
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(target)
    return str(target)
