"""The world a policy is tested in: the model (``sim``) or a reality-gap proxy (``proxy``).

The paper's real-world rows (Table I, Section V-D) and its real friction cross-test (Section
V-B) test policies on hardware whose physics is not the model's.  The proxy stands in for that
hardware: each test trial draws its own physics from stated ranges, and one camera bias is
shared by every trial of a run.  Per trial (``n`` trials, arms ``k = 1, 2``):

- ``pad_mu (n, 2)``, ``hole_mu (n,)``: factors on the pads' and the holes' friction;
- ``kc (n, 2)``, ``damping (n, 2)``: factors on each arm's impedance stiffness ``k_c``
  (Eq. W's ``K``) and its damping;
- ``mass (n,)``: a factor on the object's mass and inertia;
- ``grasp (n,)``: where the object sits in the grasp, metres along the peg (positive: held
  higher up the object, so the tips hang lower than planned);
- ``latency (n,)``: whole physics steps by which every set point is applied late;
- ``noise_seed (n,)``: the seed of the trial's set-point noise (white, per physics step).

A relative range ``r`` draws factors uniformly from ``[1 − r, 1 + r]``, an absolute one
offsets from ``[−r, r]``, the latency uniformly from the whole steps in ``[0, latency]``.  All
ranges zero is the model itself: :func:`sample_physics` then draws factors of exactly one and
offsets of exactly zero, and the simulator reproduces ``sim`` bit for bit.

Pure NumPy: applying the physics to MuJoCo's model is :mod:`mcexp.sim.rollout`'s job.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from mcexp.core.uncertainty import entrance_from_frame, frame_from_entrance

__all__ = [
    "RELATIVE",
    "WORLDS",
    "TrialPhysics",
    "WorldError",
    "WorldRanges",
    "apply_bias",
    "delay",
    "extremes",
    "physics_at",
    "sample_bias",
    "sample_physics",
    "setpoint_noise",
]

WORLDS = ("sim", "proxy")
"""The named worlds (``conf/world/``)."""
RELATIVE = ("pad_mu", "hole_mu", "kc", "damping", "mass")
"""Ranges given as a fraction of the model's value (factors ``1 ± r``)."""
_ABSOLUTE = {
    "grasp_offset": "metres along the peg",
    "latency": "seconds",
    "setpoint_noise": "metres, the standard deviation per physics step",
    "camera_bias_xy": "metres",
    "camera_bias_theta_deg": "degrees",
}
_MAX_LATENCY = 1.0
_MAX_BIAS_THETA_DEG = 45.0


class WorldError(ValueError):
    """A bad world range; ``field`` names it, the message says what is accepted."""

    def __init__(self, field: str, message: str):
        super().__init__(f"world.{message}")
        self.field, self.detail = field, message


@dataclass(frozen=True)
class WorldRanges:
    """How far the proxy's physics may stray from the model (all zero: the model).

    Relative half-ranges (fractions, each in ``[0, 1)``): ``pad_mu``, ``hole_mu``, ``kc``,
    ``damping``, ``mass``.  Absolute: ``grasp_offset`` (m, half-range along the peg),
    ``latency`` (s, the largest delay of the set points), ``setpoint_noise`` (m, standard
    deviation of white noise on every set point), ``camera_bias_xy`` (m) and
    ``camera_bias_theta_deg`` (degrees): half-ranges of the one bias of a run's pose estimate.
    """

    name: str = "sim"
    pad_mu: float = 0.0
    hole_mu: float = 0.0
    kc: float = 0.0
    damping: float = 0.0
    mass: float = 0.0
    grasp_offset: float = 0.0
    latency: float = 0.0
    setpoint_noise: float = 0.0
    camera_bias_xy: float = 0.0
    camera_bias_theta_deg: float = 0.0

    def __post_init__(self):
        if self.name not in WORLDS:
            self._fail("name", "one of " + ", ".join(repr(w) for w in WORLDS))
        for key in RELATIVE:
            value = getattr(self, key)
            if not (isinstance(value, int | float) and 0 <= value < 1):
                self._fail(key, "in [0, 1): a fraction of the model's value (0.3 is ±30 %)")
        for key, unit in _ABSOLUTE.items():
            value = getattr(self, key)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                self._fail(key, f">= 0 ({unit})")
        if self.latency > _MAX_LATENCY:
            self._fail("latency", f"at most {_MAX_LATENCY:g} s")
        if self.camera_bias_theta_deg > _MAX_BIAS_THETA_DEG:
            self._fail("camera_bias_theta_deg", f"at most {_MAX_BIAS_THETA_DEG:g} degrees")
        if self.name == "sim" and self.keys_set():
            self._fail(
                self.keys_set()[0], "0 in world=sim (the model itself); set ranges in world=proxy"
            )

    def _fail(self, key: str, accepted: str):
        raise WorldError(key, f"{key}={getattr(self, key)!r}: must be {accepted}")

    @classmethod
    def keys(cls) -> tuple[str, ...]:
        """The range keys, in declaration order."""
        return tuple(f.name for f in fields(cls) if f.name != "name")

    def keys_set(self) -> list[str]:
        """The keys whose range is not zero."""
        return [k for k in self.keys() if getattr(self, k) != 0]

    @property
    def is_model(self) -> bool:
        """Every range zero: the proxy is the model."""
        return not self.keys_set()

    def only(self, key: str) -> WorldRanges:
        """A proxy with ``key``'s range alone (the one-at-a-time sensitivity)."""
        if key not in self.keys():
            raise WorldError(key, f"{key}: unknown; accepted: {', '.join(self.keys())}")
        return WorldRanges(name="proxy", **{key: getattr(self, key)})


@dataclass(frozen=True)
class TrialPhysics:
    """Per-trial physics of ``n`` rollouts (see the module docstring for each field)."""

    pad_mu: np.ndarray
    hole_mu: np.ndarray
    kc: np.ndarray
    damping: np.ndarray
    mass: np.ndarray
    grasp: np.ndarray
    latency: np.ndarray
    noise_seed: np.ndarray
    noise_std: float = 0.0

    def __len__(self) -> int:
        return int(self.hole_mu.shape[0])

    @classmethod
    def nominal(cls, n: int) -> TrialPhysics:
        """The model's physics, ``n`` times."""
        one, zero = np.ones(n), np.zeros(n)
        return cls(
            np.ones((n, 2)),
            one,
            np.ones((n, 2)),
            np.ones((n, 2)),
            one.copy(),
            zero,
            np.zeros(n, dtype=int),
            np.zeros(n, dtype=np.uint64),
        )

    def take(self, index) -> TrialPhysics:
        """The trials ``index`` (an index array, or a repeat pattern such as ``np.tile``'s)."""
        index = np.asarray(index)
        return TrialPhysics(
            **{f.name: getattr(self, f.name)[index] for f in fields(self) if f.name != "noise_std"},
            noise_std=self.noise_std,
        )

    def row_key(self, i: int) -> bytes:
        """What decides trial ``i``'s MuJoCo model and settled start (not latency, noise)."""
        return np.concatenate(
            [
                self.pad_mu[i],
                [self.hole_mu[i]],
                self.kc[i],
                self.damping[i],
                [self.mass[i], self.grasp[i]],
            ]
        ).tobytes()

    def is_nominal(self, i: int) -> bool:
        """Trial ``i`` has the model's physics (its start is the model's settled grasp)."""
        return bool(
            np.all(self.pad_mu[i] == 1)
            and self.hole_mu[i] == 1
            and np.all(self.kc[i] == 1)
            and np.all(self.damping[i] == 1)
            and self.mass[i] == 1
            and self.grasp[i] == 0
        )

    def as_columns(self) -> dict[str, np.ndarray]:
        """One column per drawn number (for a trials table)."""
        return {
            "pad1_mu_factor": self.pad_mu[:, 0],
            "pad2_mu_factor": self.pad_mu[:, 1],
            "hole_mu_factor": self.hole_mu,
            "kc1_factor": self.kc[:, 0],
            "kc2_factor": self.kc[:, 1],
            "damping1_factor": self.damping[:, 0],
            "damping2_factor": self.damping[:, 1],
            "mass_factor": self.mass,
            "grasp_offset_mm": self.grasp * 1e3,
            "latency_steps": self.latency,
        }


def _factors(rng: np.random.Generator, r: float, shape) -> np.ndarray:
    u = rng.uniform(-1.0, 1.0, size=shape)  # always drawn: a range changes no other draw
    return 1.0 + r * u


def sample_physics(
    rng: np.random.Generator, ranges: WorldRanges, n: int, timestep: float
) -> TrialPhysics:
    """``n`` trials' physics drawn from ``ranges``; latency in whole steps of ``timestep``.

    Every field is drawn in a fixed order whatever the ranges, so changing one range changes
    no other field's draws (the one-at-a-time sensitivity compares like with like).
    """
    pad_mu = _factors(rng, ranges.pad_mu, (n, 2))
    hole_mu = _factors(rng, ranges.hole_mu, n)
    kc = _factors(rng, ranges.kc, (n, 2))
    damping = _factors(rng, ranges.damping, (n, 2))
    mass = _factors(rng, ranges.mass, n)
    grasp = ranges.grasp_offset * rng.uniform(-1.0, 1.0, size=n)
    most = math.floor(ranges.latency / timestep + 1e-9)
    fraction = rng.uniform(0.0, 1.0, size=n)
    latency = np.minimum(np.floor(fraction * (most + 1)).astype(int), most)
    noise_seed = rng.integers(0, 2**63, size=n, dtype=np.uint64)
    return TrialPhysics(
        pad_mu, hole_mu, kc, damping, mass, grasp, latency, noise_seed, ranges.setpoint_noise
    )


def sample_bias(rng: np.random.Generator, ranges: WorldRanges) -> np.ndarray:
    """The run's camera bias ``(3,)`` (m, m, rad), uniform within the ranges."""
    u = rng.uniform(-1.0, 1.0, size=3)
    scale = np.array(
        [ranges.camera_bias_xy, ranges.camera_bias_xy, np.deg2rad(ranges.camera_bias_theta_deg)]
    )
    return u * scale


def apply_bias(hole_poses: np.ndarray, bias: np.ndarray, lever: float) -> np.ndarray:
    """Hole (entrance) poses ``(..., 3)`` moved by the camera's ``bias`` ``(3,)``, which acts on
    the uncertainty's frame ``lever`` above the entrance (see :mod:`mcexp.core.uncertainty`)."""
    bias = np.asarray(bias, dtype=float)
    if not bias.any():
        return np.array(hole_poses, dtype=float)
    return entrance_from_frame(frame_from_entrance(hole_poses, lever) + bias, lever)


def delay(controls: np.ndarray, steps: np.ndarray, u0: np.ndarray) -> np.ndarray:
    """Controls ``(B, n, K)`` applied ``steps (B,)`` physics steps late: the robot holds its
    start set point ``u0 (K,)`` until the first one arrives."""
    controls = np.asarray(controls, dtype=float)
    steps = np.asarray(steps, dtype=int)
    if not steps.any():
        return controls
    out = np.empty_like(controls)
    n = controls.shape[1]
    for b, d in enumerate(steps):
        d = min(int(d), n)
        out[b, :d] = u0
        out[b, d:] = controls[b, : n - d]
    return out


def setpoint_noise(shape, seeds: np.ndarray, std: float) -> np.ndarray:
    """White set-point noise ``shape = (B, n, K)`` (m), trial ``b`` from its own seed, so a
    trial's noise is the same whatever policy runs it."""
    out = np.zeros(shape)
    if std == 0:
        return out
    for b, seed in enumerate(np.asarray(seeds, dtype=np.uint64)):
        out[b] = std * np.random.default_rng(int(seed)).standard_normal(shape[1:])
    return out


def extremes(ranges: WorldRanges, key: str) -> list[tuple[str, float]]:
    """The one-at-a-time levels of ``key``: ``(label, signed value)`` at each end of its range
    (latency and set-point noise have one end that is not the model: their largest)."""
    r = getattr(ranges, key)
    if r == 0:
        return []
    if key in ("latency", "setpoint_noise"):
        return [("high", r)]
    return [("low", -r), ("high", r)]


def physics_at(
    key: str, value: float, n: int, timestep: float, rng: np.random.Generator
) -> tuple[TrialPhysics, np.ndarray]:
    """``n`` trials with the model's physics except ``key`` at ``value`` (a signed offset as
    :func:`extremes` gives it; both arms or pads alike), and the camera bias ``(3,)``.  The
    bias ``camera_bias_xy`` is sideways (x), the direction a peg must find the bore in."""
    ph = TrialPhysics.nominal(n)
    change: dict = {}
    bias = np.zeros(3)
    if key in ("pad_mu", "kc", "damping"):
        change[key] = np.full((n, 2), 1.0 + value)
    elif key in ("hole_mu", "mass"):
        change[key] = np.full(n, 1.0 + value)
    elif key == "grasp_offset":
        change["grasp"] = np.full(n, float(value))
    elif key == "latency":
        change["latency"] = np.full(n, math.floor(value / timestep + 1e-9), dtype=int)
    elif key == "setpoint_noise":
        change["noise_seed"] = rng.integers(0, 2**63, size=n, dtype=np.uint64)
        change["noise_std"] = float(value)
    elif key == "camera_bias_xy":
        bias[0] = value
    elif key == "camera_bias_theta_deg":
        bias[2] = np.deg2rad(value)
    else:
        raise WorldError(key, f"{key}: unknown; accepted: {', '.join(WorldRanges.keys())}")
    fields_ = {f.name: getattr(ph, f.name) for f in fields(ph)}
    return TrialPhysics(**{**fields_, **change}), bias
