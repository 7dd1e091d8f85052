"""Names in a results folder that more than one layer must agree on: a leaf module.

The result files (:mod:`reacharm.outputs.results`) keep a failed attempt's files in
``DIR/<name>.failed``; the scenario loader (:mod:`reacharm.experiments.scenario`) refuses a
scenario name with that suffix, and the report (:mod:`reacharm.outputs.report`) skips it.
"""

__all__ = ["FAILED_SUFFIX"]

FAILED_SUFFIX = ".failed"
