"""Names in a results folder that more than one layer must agree on: a leaf module.

The result files (:mod:`reacharm.outputs.results`) keep a failed attempt's files in
``DIR/<name>.failed``; the scenario loader (:mod:`reacharm.experiments.scenario`) refuses a
scenario name with that suffix, and the report (:mod:`reacharm.outputs.report`) skips it.
The run files are written in one of :data:`FILE_FORMATS`, which a scenario's
``outputs.file_format`` names and the result files write.
"""

__all__ = ["FAILED_SUFFIX", "FILE_FORMATS"]

FAILED_SUFFIX = ".failed"
FILE_FORMATS = ("npz", "csv")
"""The run (and ellipsoid) files' formats: numpy archives (the default) or gzip CSV."""
