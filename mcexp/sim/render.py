"""Offscreen frames and videos of rollouts from the scene's side camera.

The control targets ``u_i`` are drawn as red spheres joined to their pad pivots by thin lines
(the virtual springs).  Rendering uses ``MUJOCO_GL=egl`` unless the environment already chose a
backend (``osmesa`` needs Debian's ``libosmesa6``).
"""

from __future__ import annotations

import os
from pathlib import Path

import mujoco
import numpy as np

from mcexp.sim.rollout import Trajectories
from mcexp.sim.scene import Scene

__all__ = ["VIDEO_SUFFIXES", "render_frames", "render_saved", "render_states", "save_video"]

_FULL = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
_TARGET_RGBA = np.array([0.9, 0.1, 0.1, 1.0], dtype=np.float32)


def _marker_y(scene: Scene) -> float:
    """Draw markers just in front of the object, toward the camera (−y)."""
    return -0.5 * scene.params.thickness - 0.005


def _add_targets(mjv_scene, scene: Scene, controls: np.ndarray, pivots: np.ndarray) -> None:
    y = _marker_y(scene)
    for u, pivot in zip(controls, pivots, strict=True):
        if mjv_scene.ngeom + 2 > mjv_scene.maxgeom:
            return
        a = np.array([u[0], y, u[1]])
        b = np.array([pivot[0], y, pivot[1]])
        g = mjv_scene.geoms[mjv_scene.ngeom]
        mujoco.mjv_initGeom(
            g,
            int(mujoco.mjtGeom.mjGEOM_SPHERE),
            np.array([0.004, 0, 0]),
            a,
            np.eye(3).ravel(),
            _TARGET_RGBA,
        )
        mjv_scene.ngeom += 1
        g = mjv_scene.geoms[mjv_scene.ngeom]
        mujoco.mjv_initGeom(
            g,
            int(mujoco.mjtGeom.mjGEOM_LINE),
            np.zeros(3),
            np.zeros(3),
            np.eye(3).ravel(),
            _TARGET_RGBA,
        )
        mujoco.mjv_connector(g, int(mujoco.mjtGeom.mjGEOM_LINE), 2.0, a, b)
        mjv_scene.ngeom += 1


def render_frames(
    scene: Scene,
    traj: Trajectories,
    index: int = 0,
    *,
    stride: int = 10,
    width: int = 480,
    height: int = 360,
    camera: str = "side",
) -> np.ndarray:
    """RGB frames ``(F, height, width, 3)`` of rollout ``index``, every ``stride`` steps.

    Needs ``traj.state`` (recorded by :class:`~mcexp.sim.rollout.Simulator`).
    """
    if not 0 <= index < traj.z.shape[0]:
        raise ValueError(f"index must be in [0, {traj.z.shape[0]}), got {index}")
    if stride < 1:
        raise ValueError(f"stride must be >= 1, got {stride}")
    steps = np.unique(np.r_[np.arange(0, traj.z.shape[1], stride), traj.z.shape[1] - 1])
    return render_states(
        scene,
        traj.fixture[index],
        traj.state[index, steps],
        traj.controls[index, steps],
        traj.pivots[index, steps],
        width=width,
        height=height,
        camera=camera,
    )


def render_states(
    scene: Scene,
    fixture: np.ndarray,
    states: np.ndarray,
    controls: np.ndarray,
    pivots: np.ndarray,
    *,
    width: int = 480,
    height: int = 360,
    camera: str = "side",
) -> np.ndarray:
    """RGB frames ``(F, height, width, 3)`` of recorded full physics ``states (F, nstate)``
    with the control targets ``controls (F, 2, 2)`` and pad pivots ``pivots (F, 2, 2)``
    drawn, the fixture at ``fixture (3,)`` (e.g. a job's ``frames.npz``: no simulation)."""
    m = mujoco.MjModel.from_xml_string(
        scene.mjcf_model.to_xml_string(), assets=scene.mjcf_model.get_assets()
    )
    scene.set_fixture(m, fixture)
    d = mujoco.MjData(m)
    frames = np.empty((len(states), height, width, 3), dtype=np.uint8)
    with mujoco.Renderer(m, height=height, width=width) as renderer:
        for f, state in enumerate(states):
            mujoco.mj_setState(m, d, np.asarray(state, dtype=float), _FULL)
            mujoco.mj_forward(m, d)
            renderer.update_scene(d, camera=camera)
            _add_targets(renderer.scene, scene, controls[f], pivots[f])
            frames[f] = renderer.render()
    return frames


def render_saved(scene: Scene, frames: dict, index: int, **kw) -> np.ndarray:
    """:func:`render_states` of rollout ``index`` of saved frames (a job's ``frames.npz``:
    ``fixture``, ``state``, ``controls``, ``pivots``)."""
    return render_states(
        scene,
        frames["fixture"][index],
        frames["state"][index],
        frames["controls"][index],
        frames["pivots"][index],
        **kw,
    )


VIDEO_SUFFIXES = (".mp4", ".gif")
"""The video formats :func:`save_video` writes."""


def save_video(path: str | os.PathLike, frames: np.ndarray, fps: float = 25.0) -> Path:
    """Write ``frames`` as an MP4 (``.mp4``, through imageio-ffmpeg) or an animated GIF."""
    import imageio.v3 as iio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    suffix = path.suffix.lower()
    if suffix == ".mp4":
        iio.imwrite(path, frames, plugin="FFMPEG", fps=fps, macro_block_size=8)
    elif suffix == ".gif":
        iio.imwrite(path, frames, duration=1000.0 / fps, loop=0, extension=".gif")
    else:
        raise ValueError(f"video path must end in .mp4 or .gif, got {path.name!r}")
    return path
