"""The camera's pose error and the one sampler of hole poses (Eq. Phi, Section II-D, V-D).

The paper draws the *target pose of the object*, ``z_tgt ~ N(z̄_tgt, Σ_tgt)`` with
``Σ_tgt = diag(σx², σy², σθ²)`` (Eq. Phi; "target states estimated from the camera"), and the
hole follows it rigidly.  Where that Gaussian sits decides how far a rotation error moves the
bore sideways, so the frame it acts in is a setting, ``frame``:

- ``target`` (the paper): the Gaussian is on the object's pose at full insertion, the grasp
  centre, ``h = tip_drop − insertion_depth`` above the bore entrance (505 mm in the calibrated
  ``pih``, 55 mm with the earlier 50 mm peg).  An
  error ``δθ`` then moves the entrance sideways by ``h sin δθ``.
- ``entrance``: the Gaussian is on the bore entrance itself (``h = 0``): a rotation tilts the
  bore about its mouth and moves it by nothing.
- ``fixture``: the Gaussian is on a frame ``pivot_depth`` below the entrance (``h =
  −pivot_depth``), e.g. a tag on the fixture's face.

Every frame is rigidly attached to the fixture at height ``h`` above the entrance along the
fixture's axis.  A sample ``ζ = ζ̄ + ε ∘ σ`` of that frame's pose gives the entrance pose that
MuJoCo's fixture takes, ``(ζx + h sin ζθ, ζy − h cos ζθ, ζθ)``.  Training scenarios, test
trials, success maps, the probe and the notebooks all draw through :func:`sample_hole_poses`.

Pure NumPy: the scene's geometry comes in as two numbers (``tip_drop``, ``insertion_depth``)
through any object that has them (:class:`~mcexp.sim.scene.SceneParams`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "CAMERA_SIGMA_THETA_DEG",
    "CAMERA_SIGMA_XY",
    "FRAMES",
    "PoseUncertainty",
    "UncertaintyError",
    "entrance_from_frame",
    "entrance_lateral_std",
    "frame_from_entrance",
    "sample_hole_poses",
]

CAMERA_SIGMA_XY = 0.34e-3
"""The paper's camera: σx = σy = 0.34 mm (Section V-D, an AprilTag test)."""
CAMERA_SIGMA_THETA_DEG = 3.63
"""The paper's camera: σθ = 3.63° (Section V-D)."""
FRAMES = ("target", "entrance", "fixture")
"""Where the Gaussian acts; see the module docstring."""
MAX_SIGMA_THETA_DEG = 45.0
"""Beyond this a pose "estimate" says nothing about the hole's orientation."""


class UncertaintyError(ValueError):
    """A bad uncertainty setting; ``field`` names it, the message says what is accepted."""

    def __init__(self, field: str, message: str):
        super().__init__(f"uncertainty.{message}")
        self.field, self.detail = field, message


@dataclass(frozen=True)
class PoseUncertainty:
    """The camera's pose error: standard deviations and the frame they act in.

    ``sigma_xy`` (m) for both translations, ``sigma_theta_deg`` (degrees), ``frame`` one of
    :data:`FRAMES`, ``pivot_depth`` (m below the entrance; used by ``frame="fixture"``).
    """

    sigma_xy: float = CAMERA_SIGMA_XY
    sigma_theta_deg: float = CAMERA_SIGMA_THETA_DEG
    frame: str = "target"
    pivot_depth: float = 0.05

    def __post_init__(self):
        if not (math.isfinite(self.sigma_xy) and self.sigma_xy >= 0):
            self._fail("sigma_xy", ">= 0 (metres)")
        if not (0 <= self.sigma_theta_deg <= MAX_SIGMA_THETA_DEG):
            self._fail("sigma_theta_deg", f"between 0 and {MAX_SIGMA_THETA_DEG:g} (degrees)")
        if self.frame not in FRAMES:
            self._fail("frame", "one of " + ", ".join(repr(f) for f in FRAMES))
        if not (math.isfinite(self.pivot_depth) and self.pivot_depth >= 0):
            self._fail("pivot_depth", ">= 0 (metres below the bore entrance)")

    def _fail(self, name: str, accepted: str):
        raise UncertaintyError(name, f"{name}={getattr(self, name)!r}: must be {accepted}")

    @property
    def sigma(self) -> np.ndarray:
        """Standard deviations ``(σx, σy, σθ)`` (m, m, rad)."""
        return np.array([self.sigma_xy, self.sigma_xy, np.deg2rad(self.sigma_theta_deg)])

    def lever(self, geometry) -> float:
        """Height ``h`` (m) of the frame's origin above the bore entrance, along the fixture's
        axis, for a scene ``geometry`` with ``tip_drop`` and ``insertion_depth``."""
        if self.frame == "target":
            return float(geometry.tip_drop - geometry.insertion_depth)
        if self.frame == "fixture":
            return -float(self.pivot_depth)
        return 0.0

    def scaled(self, xy: float = 1.0, theta: float = 1.0) -> PoseUncertainty:
        """A copy with ``σx, σy`` times ``xy`` and ``σθ`` times ``theta``."""
        return PoseUncertainty(
            self.sigma_xy * xy, self.sigma_theta_deg * theta, self.frame, self.pivot_depth
        )


def entrance_from_frame(frame_pose: np.ndarray, lever: float) -> np.ndarray:
    """Entrance (fixture) poses ``(..., 3)`` of frame poses ``(..., 3)`` at height ``lever``."""
    frame_pose = np.asarray(frame_pose, dtype=float)
    if lever == 0:
        return frame_pose.copy()
    th = frame_pose[..., 2]
    return np.stack(
        [frame_pose[..., 0] + lever * np.sin(th), frame_pose[..., 1] - lever * np.cos(th), th],
        axis=-1,
    )


def frame_from_entrance(hole_pose: np.ndarray, lever: float) -> np.ndarray:
    """The inverse of :func:`entrance_from_frame`."""
    hole_pose = np.asarray(hole_pose, dtype=float)
    if lever == 0:
        return hole_pose.copy()
    th = hole_pose[..., 2]
    return np.stack(
        [hole_pose[..., 0] - lever * np.sin(th), hole_pose[..., 1] + lever * np.cos(th), th],
        axis=-1,
    )


def sample_hole_poses(
    rng: np.random.Generator,
    uncertainty: PoseUncertainty,
    geometry,
    n: int,
    estimate: np.ndarray | None = None,
) -> np.ndarray:
    """``n`` entrance poses ``(n, 3)`` whose frame pose is drawn from ``N(ζ̄, diag(σ²))``.

    ``estimate`` is the estimated entrance pose (default: the origin, level); ``ζ̄`` is the
    frame's pose over it.  Each sample stands for probability ``p_s = 1/n``.  The generator
    draws ``n × 3`` standard normals, in that order, whatever the frame.
    """
    h = uncertainty.lever(geometry)
    estimate = np.zeros(3) if estimate is None else np.asarray(estimate, dtype=float)
    centre = frame_from_entrance(estimate, h)
    frames = centre + rng.standard_normal((n, 3)) * uncertainty.sigma
    return entrance_from_frame(frames, h)


def entrance_lateral_std(uncertainty: PoseUncertainty, geometry) -> float:
    """Standard deviation (m) of the entrance's sideways offset from its estimate.

    With ``θ ~ N(0, σθ²)``, ``E[sin² θ] = (1 − exp(−2σθ²))/2``, so the offset
    ``δx = ε_x σx + h sin θ`` has variance ``σx² + h² (1 − exp(−2σθ²))/2``.
    """
    h = uncertainty.lever(geometry)
    s_th = np.deg2rad(uncertainty.sigma_theta_deg)
    return float(math.sqrt(uncertainty.sigma_xy**2 + h * h * (1 - math.exp(-2 * s_th**2)) / 2))
