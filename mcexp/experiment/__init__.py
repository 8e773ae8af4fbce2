"""Training and testing policies: the batch objective (:mod:`.objective`), the training loop
(:mod:`.train`), paired test trials (:mod:`.evaluate`), the Hydra config and app
(:mod:`.config`, :mod:`.app`), the resumable job folder (:mod:`.job`, :mod:`.checkpoint`,
:mod:`.jobfolder`) and replaying a job (:mod:`.replay`).

These modules are the pipeline: the training stages of ``dvc.yaml`` depend on them alone.
Imports :mod:`mcexp.sim` and :mod:`mcexp.core`, never a layer above.
"""
