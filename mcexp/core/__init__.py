"""The paper's mathematics, pure NumPy: the quasi-static model (:mod:`.model`), the cost
(:mod:`.costs`), DMPs (:mod:`.dmp`), the black-box optimisers (:mod:`.optim`), the camera's pose
error (:mod:`.uncertainty`) and the proxy world's ranges and draws (:mod:`.world`).

The bottom layer: it imports no other layer of mcexp, and no I/O, plotting, MuJoCo or Hydra
(the import contracts in ``pyproject.toml``, checked by ``make lint``).
"""
