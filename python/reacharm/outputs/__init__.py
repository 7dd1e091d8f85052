"""Outputs: result files (:mod:`.results`), figures (:mod:`.figures`, :mod:`.figures_run`,
:mod:`.figures_workspace`, :mod:`.figures_stability`), the stability files
(:mod:`.stability`), the HTML report (:mod:`.report`), and the shared helpers: atomic
writes (:mod:`.atomic`), JSON (:mod:`.jsonio`), tables (:mod:`.tables`) and the progress
line (:mod:`.progress`).
"""
