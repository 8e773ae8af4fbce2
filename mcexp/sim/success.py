"""Did a trial succeed, and if not, why: one function, :func:`judge`.

A trial succeeds when, at the last step, every peg reaches at least ``depth_fraction`` of the
insertion depth into the straight bore of its hole (past the chamfer), the object's orientation
is within ``angle_tol_deg`` of the hole's, both pads still hold the grasp faces, and nothing
diverged.  Otherwise the first matching reason, in this order, names the failure:

``diverged``
    the simulation produced NaN or absurd speeds.
``unstable``
    at some moment while both pads held it the controls crossed the contacts,
    ``(u1 − u2)·(c1 − c2) < 0`` (the third entry of Eq. Hessian negative: the unstable mode
    of Section IV-B), and the object ended
    turned by more than ``unstable_angle_deg`` (default 30°) from the hole: the grasp let it
    rotate away.  An object twisted that far by hitting a wall, with controls that never
    crossed, is ``misaligned`` instead.
``dropped``
    a pad's pivot ended more than ``hold_tol`` from its contact point ``c_i(z)`` (default 20 mm,
    most of the way off the 50 mm grasp face; a holding grasp keeps this under a millimetre)
    while the object slid down through the grasp, or after it was inserted: the grasp let go.
``jammed``
    either the pads were driven down past an object that stuck above the bore (pivots more
    than ``hold_tol`` below their contact points), or the peg is over its hole and upright
    but not deep enough: stuck on the chamfer or wedged in the bore.
``misaligned``
    the peg is tilted by more than ``angle_tol_deg`` from the hole (default 5°, beyond what a
    1 mm clearance bore lets a peg tilt once inside), or not over its hole's mouth: sitting on
    a wall or beside the fixture.  Checked before the plain ``jammed`` case.

The defaults are what a person watching the side camera would call it: a peg half-way into
the straight bore is visibly in the hole; one resting on the chamfer is not; a peg that slid
out between the pads was dropped.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from mcexp.core import model as quasistatic
from mcexp.core.params import SceneParams

if TYPE_CHECKING:  # judging reads recorded arrays; it needs no MuJoCo
    from mcexp.sim.rollout import Trajectories

__all__ = ["REASONS", "Outcome", "SuccessCriteria", "entry_tilt", "grasp_mode", "judge"]

REASONS = ("success", "diverged", "unstable", "dropped", "jammed", "misaligned")


@dataclass(frozen=True)
class SuccessCriteria:
    """Thresholds of :func:`judge` (see the module docstring for why these defaults)."""

    depth_fraction: float = 0.5
    angle_tol_deg: float = 5.0
    unstable_angle_deg: float = 30.0
    hold_tol: float = 0.02

    def __post_init__(self):
        if not 0 < self.depth_fraction <= 1:
            raise ValueError(f"depth_fraction must be in (0, 1], got {self.depth_fraction!r}")
        if not 0 < self.angle_tol_deg < self.unstable_angle_deg:
            raise ValueError(
                "need 0 < angle_tol_deg < unstable_angle_deg, got "
                f"{self.angle_tol_deg!r} and {self.unstable_angle_deg!r}"
            )
        if not self.hold_tol > 0:
            raise ValueError(f"hold_tol must be > 0 (m), got {self.hold_tol!r}")


@dataclass
class Outcome:
    """Per trial ``(B,)``: ``success``, ``reason`` (one of :data:`REASONS`), ``angle_error``
    (rad), ``max_slip`` (m); per peg ``(B, M)``: ``depth`` into the straight bore and
    ``lateral`` offset from the hole's axis (m, in the fixture frame)."""

    success: np.ndarray
    reason: np.ndarray
    depth: np.ndarray
    lateral: np.ndarray
    angle_error: np.ndarray
    max_slip: np.ndarray


def grasp_mode(traj: Trajectories) -> np.ndarray:
    """``(u1 − u2)·(c1 − c2)`` at every step, ``(B, n)``: the sign of Eq. Hessian's third entry.

    Positive: the controls squeeze without crossing (stable); ``<= 0``: crossed (unstable).
    """
    u, c = traj.controls, traj.contacts
    with np.errstate(invalid="ignore"):
        return np.sum((u[..., 0, :] - u[..., 1, :]) * (c[..., 0, :] - c[..., 1, :]), axis=-1)


def _wrap(angle):
    return (angle + np.pi) % (2 * np.pi) - np.pi


def entry_tilt(traj: Trajectories, params: SceneParams) -> np.ndarray:
    """The object's tilt from its hole (rad, ``(B,)``) at the first step where a peg's lowest
    corner comes down to the fixture's top surface (the chamfer's top, ``chamfer`` above the
    bore entrance in the fixture frame); NaN where no corner ever gets that low.

    It tells a policy's strategy: a straight insertion meets the fixture square (its tilt is
    the hole's own error), a corner-first one tilted by tens of degrees.
    """
    half = 0.5 * params.peg_width
    corners = np.stack(
        [
            np.concatenate([params.peg_offsets - half, params.peg_offsets + half]),
            np.full(2 * params.n_pegs, -params.tip_drop),
        ],
        -1,
    )
    z, hole = traj.z, traj.fixture
    world = quasistatic.contact_points(z, corners)  # (B, n, C, 2)
    rot = quasistatic.rotation(hole[:, 2])  # (B, 2, 2)
    local = np.einsum("bji,bncj->bnci", rot, world - hole[:, None, None, :2])
    # fmin skips NaN (a diverged or padded step) and gives NaN, silently, where every corner
    # is NaN; NaN <= chamfer is False: that step did not reach the fixture
    low = np.fmin.reduce(local[..., 1], axis=-1) <= params.chamfer  # (B, n)
    reached = low.any(axis=-1)
    first = np.argmax(low, axis=-1)
    tilt = _wrap(z[np.arange(len(z)), first, 2] - hole[:, 2])
    return np.where(reached, tilt, np.nan)


def judge(
    traj: Trajectories, params: SceneParams, criteria: SuccessCriteria = SuccessCriteria()
) -> Outcome:
    """Judge every trial of ``traj`` at its last step (see the module docstring)."""
    z, hole = traj.z[:, -1], traj.fixture
    tips_body = np.stack([params.peg_offsets, np.full(params.n_pegs, -params.tip_drop)], -1)
    tips = quasistatic.contact_points(z, tips_body)  # (B, M, 2) world tips
    local = np.einsum("bji,bmj->bmi", quasistatic.rotation(hole[:, 2]), tips - hole[:, None, :2])
    depth = -local[..., 1]
    lateral = local[..., 0] - params.peg_offsets
    angle_error = _wrap(z[:, 2] - hole[:, 2])
    max_slip = traj.slip[:, -1].max(axis=-1)

    inserted = np.all(
        (depth >= criteria.depth_fraction * params.insertion_depth)
        & (np.abs(lateral) <= 0.5 * params.hole_width),
        axis=-1,
    )
    over_mouth = np.all(np.abs(lateral) <= 0.5 * params.hole_width + params.chamfer, axis=-1)
    tilt = np.abs(angle_error)
    pads = traj.pivots[:, -1]
    mode = grasp_mode(traj)
    with np.errstate(invalid="ignore"):
        held_then = traj.slip.max(axis=-1) <= criteria.hold_tol
        crossed = np.any((mode < 0) & held_then, axis=-1)
    # Pivot height over its contact point along the object's axis: > 0 when the object slid
    # down through the pads, < 0 when the pads were pushed down past it.
    axis = np.stack([-np.sin(z[:, 2]), np.cos(z[:, 2])], -1)
    axial = np.einsum("bni,bi->b", pads - traj.contacts[:, -1], axis) / 2
    with np.errstate(invalid="ignore"):
        lost = ~(max_slip <= criteria.hold_tol)
        misaligned = (tilt > np.deg2rad(criteria.angle_tol_deg)) | ~over_mouth
        conditions = [
            traj.diverged,
            crossed & (tilt > np.deg2rad(criteria.unstable_angle_deg)),
            lost & ((axial > 0) | inserted),
            lost,
            misaligned,
            ~inserted,
        ]
    names = ["diverged", "unstable", "dropped", "jammed", "misaligned", "jammed"]
    reason = np.select(conditions, names, default="success")
    return Outcome(
        success=reason == "success",
        reason=reason,
        depth=depth,
        lateral=lateral,
        angle_error=angle_error,
        max_slip=max_slip,
    )
