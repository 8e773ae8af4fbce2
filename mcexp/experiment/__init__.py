"""Training and testing policies: the batch objective (:mod:`.objective`), the training loop
(:mod:`.train`), paired test trials (:mod:`.evaluate`), the Hydra config and app
(:mod:`.config`, :mod:`.app`), the resumable job folder (:mod:`.job`, :mod:`.checkpoint`,
:mod:`.jobfolder`, its typed contents :mod:`.result`), replaying a job (:mod:`.replay`) and
bringing an older job folder to the current format (:mod:`.upgrade`).

These modules are the pipeline: the training stages of ``dvc.yaml`` depend on them alone.
Imports :mod:`mcexp.sim` and :mod:`mcexp.core`, never a layer above.
"""
