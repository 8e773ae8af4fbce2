"""The report of finished sweeps (``mcexp report``): Table I over training seeds, the friction
and stability studies, the proxy world, the figures and ``report.md``.  By concern:

- :mod:`.collect`: finding job folders and reading them into the jobs table (one row per
  job), and reading ``mcexp transfer``'s and ``mcexp calibration``'s folders;
- :mod:`.tables`: the tables as numbers (Table I, friction, stability, proxy, gap
  sensitivity);
- :mod:`.views`: the tables as printed (cells as text, Markdown, LaTeX);
- :mod:`.targets`: the verdicts in words (each target met, NOT met or not measured);
- :mod:`.figures`: which jobs each figure of :mod:`mcexp.analysis.plots` draws;
- :mod:`.build`: the report's folder, ``report.md`` section by section;
- :mod:`.cli`: the command line (``mcexp report``).

The statistics (Wilson intervals, McNemar tests, paired trials) live in
:mod:`mcexp.analysis.stats`.
"""
