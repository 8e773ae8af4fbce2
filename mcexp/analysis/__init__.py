"""What the experiments mean, read from finished job folders: tables and ``report.md``
(:mod:`.report`), the calibration's predictions (:mod:`.predictions`, and the report's section
on them, :mod:`.predictions_section`), statistics
(:mod:`.stats`), comparing two sweeps (:mod:`.compare`) and figures (:mod:`.plots`).

It never simulates (an import contract holds it to that); studies that re-simulate live in
:mod:`mcexp.studies`.
"""
