"""Training and testing policies: the batch objective (:mod:`.objective`), the training loop
(:mod:`.train`), paired test trials (:mod:`.evaluate`), the Hydra config and app
(:mod:`.config`, :mod:`.app`), the resumable job folder (:mod:`.job`, :mod:`.checkpoint`),
replaying a job (:mod:`.replay`), testing finished policies in the proxy world
(:mod:`.transfer`) and the benchmark (:mod:`.bench`).

Imports :mod:`mcexp.sim` and :mod:`mcexp.core`, never :mod:`mcexp.analysis`.
"""
