"""mcexp: planning stable, robust multi-contact manipulation.

Implements "A Planning Framework for Stable Robust Multi-Contact Manipulation" (Yang et al.):
the quasi-static model (:mod:`mcexp.core.model`), the paper's cost (:mod:`mcexp.core.costs`), DMPs
(:mod:`mcexp.core.dmp`) and black-box optimisers (:mod:`mcexp.core.optim`).  The core is pure NumPy;
I/O lives at the edge (:mod:`mcexp.experiment.checkpoint`).
"""

import ctypes.util
import importlib.metadata
import os
import platform
import sys

__version__ = "0.1.0"

NUMPY_ABOVE_X86_V3 = "X86_V4 AVX512_ICL AVX512_SPR"
"""NumPy's (2.4 and later) dispatched targets beyond x86-64-v3 (AVX2, FMA): the AVX-512 paths,
which round ``exp`` and ``log`` differently in the last bit."""
OPENBLAS_CORE = "Haswell"
"""The OpenBLAS kernels (NumPy's and SciPy's) for every x86-64-v3 processor: AVX-512 ones
(SkylakeX, Cooperlake) sum a matrix product in another order."""


def _cpu_flags() -> frozenset[str]:
    """The x86-64 processor's feature flags (/proc/cpuinfo); none elsewhere."""
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return frozenset()
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as f:
            line = next((line for line in f if line.startswith("flags")), "flags:")
    except OSError:
        return frozenset()
    return frozenset(line.split(":", 1)[1].split())


def _avx2_fma() -> bool:
    """Whether this processor runs x86-64-v3 code (``avx2`` and ``fma`` among its flags)."""
    return {"avx2", "fma"} <= _cpu_flags()


def _numpy_names_x86_v3() -> bool:
    """Whether the installed NumPy names its targets as :data:`NUMPY_ABOVE_X86_V3` does (2.4 and
    later; NumPy warns of an unknown name in ``NPY_DISABLE_CPU_FEATURES`` when it loads)."""
    try:
        major, minor = (int(p) for p in importlib.metadata.version("numpy").split(".")[:2])
    except (importlib.metadata.PackageNotFoundError, ValueError):
        return False
    return (major, minor) >= (2, 4)


def _pin_kernels() -> dict:
    """The same floating-point results on every x86-64 processor with AVX2: NumPy without its
    AVX-512 paths and OpenBLAS with its Haswell kernels (``MCEXP_NATIVE_KERNELS=1`` keeps the
    processor's own).

    A training amplifies a difference in the last bit: the robust DMP trained on the same
    scenarios, once with these kernels and once with an AVX-512 processor's own, inserted 14
    and 18 of the same 20 held-out trials.  NumPy and OpenBLAS read these variables when they
    load, so this runs before any mcexp module imports NumPy, and the sweeps' worker processes
    inherit them; a variable the user set is kept.  Where NumPy was imported first (a
    notebook's kernel), this process keeps the kernels it loaded with (:func:`kernels` says so).
    PyTorch's kernels (``method=ppo``) are not pinned.
    """
    if os.environ.get("MCEXP_NATIVE_KERNELS") == "1":
        return {"pinned": False, "why": "MCEXP_NATIVE_KERNELS=1"}
    if not _avx2_fma():
        return {"pinned": False, "why": "not an x86-64 processor with AVX2 and FMA"}
    if not _numpy_names_x86_v3():
        return {"pinned": False, "why": "NumPy older than 2.4 names its targets otherwise"}
    os.environ.setdefault("OPENBLAS_CORETYPE", OPENBLAS_CORE)
    os.environ.setdefault("NPY_DISABLE_CPU_FEATURES", NUMPY_ABOVE_X86_V3)
    if "numpy" in sys.modules:
        return {
            "pinned": False,
            "why": "NumPy was imported before mcexp: this process keeps its kernels",
        }
    return {
        "pinned": True,
        "why": f"NumPy to x86-64-v3, OpenBLAS {os.environ['OPENBLAS_CORETYPE']}",
    }


_KERNELS = _pin_kernels()


def kernels() -> dict:
    """Whether this process computes with the pinned kernels (``pinned``) and why (``why``);
    once NumPy is loaded, checked against the targets it dispatches to."""
    state = dict(_KERNELS)
    if state["pinned"] and "numpy" in sys.modules:
        try:
            from numpy._core._multiarray_umath import __cpu_features__ as found
        except ImportError:
            return state
        kept = [name for name in NUMPY_ABOVE_X86_V3.split() if found.get(name)]
        if kept:
            state = {"pinned": False, "why": f"NumPy dispatches to {' '.join(kept)}"}
    return state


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
