"""Studies that re-simulate finished policies or probe the scene: the straight-insertion probe
(:mod:`.probe`), the calibration of the scene's open quantities (:mod:`.calibration`), the
sensitivity study (:mod:`.sensitivity`), success maps (:mod:`.maps`), the proxy world's transfer
(:mod:`.transfer`), the physics timestep (:mod:`.fidelity`), convergence (:mod:`.convergence`)
and the benchmark (:mod:`.bench`).

Above :mod:`mcexp.analysis` (whose statistics they use); below the book's helpers
(:mod:`mcexp.notebook`) and the command line (:mod:`mcexp.cli`).
"""
