"""Experiments: scenario files, their runs, where the runs execute, metrics and checks.

:mod:`.scenario` loads and validates a scenario (:func:`~.scenario.load`,
:func:`~.scenario.from_dict`) and expands it into :class:`~.run_spec.RunSpec` runs;
:mod:`.runs` executes one run on an engine; :mod:`.parallel` spreads runs over workers
(in this process, local processes, Dask); :mod:`.sweep` runs whole scenarios and collects
:class:`~.sweep.ScenarioResult` objects; :mod:`.metrics` and :mod:`.checks` score them, into
the typed records of :mod:`.records` and :mod:`.checks` (``Metrics``, ``CheckOutcome``, ...).
"""
