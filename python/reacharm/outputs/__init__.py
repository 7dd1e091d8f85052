"""Outputs: result files (:mod:`.results`), figures (:mod:`.figures`, :mod:`.figures_run`,
:mod:`.figures_workspace`, :mod:`.figures_stability`, drawn with :mod:`.figure_style`), the
stability files (:mod:`.stability`), the HTML report (:mod:`.report`), and the shared
helpers: atomic writes (:mod:`.atomic`), JSON (:mod:`.jsonio`), tables (:mod:`.tables`) and
the progress line (:mod:`.progress`).
"""
