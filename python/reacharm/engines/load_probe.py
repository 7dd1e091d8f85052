"""Child process of :func:`reacharm.engines.verify.probe`: load, instantiate and initialise
an unpacked FMU's binary, then exit 0; a damaged binary kills this process, not its parent.

Run as a script (``python load_probe.py UNZIPDIR SPEC_JSON``) so that only fmpy is imported.
"""

import json
import sys

from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model, FMU2Slave
from fmpy.fmi3 import FMU3Model, FMU3Slave


def main() -> int:
    unzipdir, spec = sys.argv[1], json.loads(sys.argv[2])
    fmi3 = spec.get("fmi") == 3
    classes = (("cs", FMU3Slave), ("me", FMU3Model)) if fmi3 else (("cs", FMU2Slave), ("me", FMU2Model))
    for kind, cls in classes:
        if not spec.get(kind):
            continue
        fmu = cls(guid=spec["guid"], unzipDirectory=unzipdir, modelIdentifier=spec[kind], instanceName="probe")
        if fmi3:
            fmu.instantiate(logMessage=lambda *args: None)
        else:
            fmu.instantiate()
        try:  # runs the model's code once; an FMU may refuse its defaults, which is no crash
            if fmi3:
                fmu.enterInitializationMode(startTime=0.0)
            else:
                fmu.setupExperiment(startTime=0.0)
                fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            fmu.terminate()
        except FMICallException:
            pass
        fmu.freeInstance()
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except Exception as e:  # the parent reports the last line
        print(f"{type(e).__name__}: {e}", file=sys.stderr)
        sys.exit(3)
