"""What the experiments mean: tables and ``report.md`` (:mod:`.report`), figures
(:mod:`.plots`), success maps (:mod:`.maps`), the straight-insertion probe and the sensitivity
study (:mod:`.probe`, :mod:`.sensitivity`) and the notebooks' helpers (:mod:`.notebook`).

The top layer: it may import every other; nothing imports it.
"""
