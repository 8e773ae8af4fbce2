"""mcexp: planning stable, robust multi-contact manipulation.

Implements "A Planning Framework for Stable Robust Multi-Contact Manipulation" (Yang et al.):
the quasi-static model (:mod:`mcexp.core.model`), the paper's cost (:mod:`mcexp.core.costs`), DMPs
(:mod:`mcexp.core.dmp`) and black-box optimisers (:mod:`mcexp.core.optim`).  The core is pure NumPy;
I/O lives at the edge (:mod:`mcexp.experiment.checkpoint`).
"""

import ctypes.util
import os

__version__ = "0.1.0"


def _choose_gl_backend() -> None:
    """Offscreen rendering: EGL by default, OSMesa where EGL is missing (Debian libosmesa6).

    MuJoCo reads ``MUJOCO_GL`` when it is first imported, so this runs before any mcexp module
    imports it; a backend the user chose is kept.
    """
    if "MUJOCO_GL" in os.environ:
        return
    if ctypes.util.find_library("EGL") is None and ctypes.util.find_library("OSMesa"):
        os.environ["MUJOCO_GL"] = "osmesa"
        os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
    else:
        os.environ["MUJOCO_GL"] = "egl"
        os.environ.setdefault("PYOPENGL_PLATFORM", "egl")


_choose_gl_backend()
