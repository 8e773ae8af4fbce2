"""mcexp: planning stable, robust multi-contact manipulation.

Implements "A Planning Framework for Stable Robust Multi-Contact Manipulation" (Yang et al.):
the quasi-static model (:mod:`mcexp.model`), the paper's cost (:mod:`mcexp.costs`), DMPs
(:mod:`mcexp.dmp`) and black-box optimisers (:mod:`mcexp.optim`).  The core is pure NumPy;
I/O lives at the edge (:mod:`mcexp.checkpoint`).
"""

__version__ = "0.1.0"
