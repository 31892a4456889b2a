"""The imitation reward: a weighted sum of bounded terms, each in [0, 1].

The paper (section 8.5) names three terms (forward velocity at 1 m/s; pose and joint angular
velocity against the clip; an L2 torque penalty); the released code adds end effectors, root
height and centre-of-mass velocity. Every term is ``exp(-scale * error)``, so the weighted sum is
in [0, 1] when the weights sum to 1. The keys of :func:`reward_terms` are exactly the names of
the weights in :class:`RewardConfig`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from plaid.physics.biped import JOINTS
from plaid.task.observations import sample_heights

#: Joint weights in the pose error ("DiffWeight" of the released character): ankles 0.2, rest 0.3.
JOINT_WEIGHTS = np.array([0.2 if j.endswith("ankle") else 0.3 for j in JOINTS])

TERMS: tuple[str, ...] = ("pose", "joint_velocity", "velocity", "end_effector", "root_height",
                          "torque")


@dataclass(frozen=True)
class RewardWeights:
    """Weight of each term; they must sum to 1."""

    pose: float = 0.45
    """Joint angles against the clip's."""
    joint_velocity: float = 0.05
    """Joint angular velocities against the clip's."""
    velocity: float = 0.2
    """Forward velocity of the centre of mass against the target speed (the paper's velocity term)."""
    end_effector: float = 0.15
    """The feet and forearms (their bodies' origins: ankles and elbows) relative to the root
    against the clip's."""
    root_height: float = 0.1
    """Root height above the ground against the clip's."""
    torque: float = 0.05
    """Joint torques relative to their limits (the paper's L2 torque penalty, bounded)."""

    def __post_init__(self) -> None:
        values = dataclasses.asdict(self)
        for name, w in values.items():
            if not w >= 0:
                raise ValueError(f"reward weight {name!r} = {w} must be >= 0")
        total = sum(values.values())
        if abs(total - 1.0) > 1e-6:
            raise ValueError(
                f"reward weights must sum to 1, got {total:.6f} "
                f"({', '.join(f'{k}={v}' for k, v in values.items())})"
            )


@dataclass(frozen=True)
class RewardScales:
    """Each term is ``exp(-scale * error)``."""

    pose: float = 2.0
    """Per rad^2 of weighted squared joint-angle error."""
    joint_velocity: float = 0.01
    """Per (rad/s)^2 of weighted squared joint-velocity error."""
    velocity: float = 2.0
    """Per (m/s)^2 of forward centre-of-mass velocity error."""
    end_effector: float = 20.0
    """Per m^2 of summed squared end-effector position error."""
    root_height: float = 40.0
    """Per m^2 of root-height error."""
    torque: float = 2.0
    """Per unit of mean squared torque / torque limit."""

    def __post_init__(self) -> None:
        for name, s in dataclasses.asdict(self).items():
            if not s >= 0:
                raise ValueError(f"reward scale {name!r} = {s} must be >= 0")


@dataclass(frozen=True)
class RewardConfig:
    """The imitation reward as it is scored; what shapes training only (the speed gate, other
    weights, foothold shaping) is ``env.training`` (``plaid.task.shaping``)."""

    weights: RewardWeights = RewardWeights()
    scales: RewardScales = RewardScales()
    target_speed: float = 1.0
    """Forward speed the velocity term rewards (m/s)."""

    def __post_init__(self) -> None:
        if not self.target_speed > 0:
            raise ValueError(f"reward.target_speed must be > 0, got {self.target_speed!r}")


def reward_terms(
    config: RewardConfig,
    joint_angles: np.ndarray,
    ref_angles: np.ndarray,
    joint_velocities: np.ndarray,
    ref_velocities: np.ndarray,
    com_velocity: np.ndarray,
    end_effectors: np.ndarray,
    ref_end_effectors: np.ndarray,
    root_height: np.ndarray,
    ref_root_height: np.ndarray,
    torque_fraction: np.ndarray,
) -> dict[str, np.ndarray]:
    """Each term, ``(n,)`` in [0, 1], keyed by the names of :class:`RewardWeights`.

    Angles ``(n, 11)``; ``com_velocity`` ``(n,)`` forward; end effectors ``(n, k, 2)`` relative
    to the root; heights ``(n,)``; ``torque_fraction`` ``(n, 11)``, torque over its limit.
    """
    s = config.scales
    # sums along each row, not matmuls: a row's numbers do not depend on the batch it is in;
    # and one axis at a time: ``sum(axis=(1, 2))`` sums a batch of one row as one run of 8 (in
    # pairs), a larger batch axis by axis, so a lone row's term differed in its last bit
    pose_err = (((joint_angles - ref_angles) ** 2) * JOINT_WEIGHTS).sum(axis=-1)
    vel_err = (((joint_velocities - ref_velocities) ** 2) * JOINT_WEIGHTS).sum(axis=-1)
    ee_err = ((end_effectors - ref_end_effectors) ** 2).sum(axis=2).sum(axis=1)
    return {
        "pose": np.exp(-s.pose * pose_err),
        "joint_velocity": np.exp(-s.joint_velocity * vel_err),
        "velocity": np.exp(-s.velocity * (com_velocity - config.target_speed) ** 2),
        "end_effector": np.exp(-s.end_effector * ee_err),
        "root_height": np.exp(-s.root_height * (root_height - ref_root_height) ** 2),
        "torque": np.exp(-s.torque * (torque_fraction**2).mean(axis=1)),
    }


def imitation_terms(config: RewardConfig, physics, reference: tuple, clip_bodies: np.ndarray,
                    body_positions: np.ndarray, com_velocity: np.ndarray,
                    root_height: np.ndarray) -> dict[str, np.ndarray]:
    """:func:`reward_terms` of the bipeds of ``physics`` (a ``plaid.physics.batch.BatchPhysics``)
    against the clip: ``reference`` is the clip's (angles, angular velocities, root height) at
    each env's phase and ``clip_bodies`` its bodies there, ``(n, 12, 4)`` ((x, z) relative to
    the root, then velocity); ``body_positions`` ``(n, 12, 2)`` and ``com_velocity`` (forward)
    come from the physics' kinematics, ``root_height`` from the observation."""
    ref_angles, ref_velocities, ref_height = reference
    ee = physics.index.end_effectors
    return reward_terms(
        config,
        joint_angles=physics.joint_angles(),
        ref_angles=ref_angles,
        joint_velocities=physics.joint_velocities(),
        ref_velocities=ref_velocities,
        com_velocity=com_velocity,
        end_effectors=body_positions[:, ee] - body_positions[:, :1],
        ref_end_effectors=clip_bodies[:, ee, :2],
        root_height=root_height,
        ref_root_height=ref_height,
        torque_fraction=physics.torque_fraction(),
    )


def hanging_soles(soles: np.ndarray, radius: float, heights: np.ndarray, surface: np.ndarray,
                  x_min: float, dx: float, reach: float = 0.02, hole: float = 0.1) -> np.ndarray:
    """How many of each env's heel and toe spheres bear on nothing, ``(n,)``: a sphere whose
    bottom is at most ``reach`` above the surface under it (``surface``, the ground with its
    gaps filled; below it counts too), where the ground itself lies more than ``hole`` below
    that surface (a gap). ``soles`` ``(n, k, 2)`` are the spheres' centres (x, z), ``heights``
    and ``surface`` ``(n, points)`` on the grid ``x_min + dx * i``.

    A toe over a gap's near edge while its foot stands, or a heel short of the far edge as it
    lands, is such a sphere; a foot swinging over a gap above ``reach`` is not.
    """
    x, bottom = soles[..., 0], soles[..., 1] - radius
    ground = sample_heights(heights, slice(None), x_min, dx, x)
    rim = sample_heights(surface, slice(None), x_min, dx, x)
    return ((bottom < rim + reach) & (ground < rim - hole)).sum(axis=-1)


def total_reward(config: RewardConfig, terms: dict[str, np.ndarray],
                 com_velocity: np.ndarray | None = None, hanging: np.ndarray | None = None,
                 weights: RewardWeights | None = None, speed_gate: float = 0.0,
                 foothold: float = 0.0) -> np.ndarray:
    """The weighted sum of the terms, by ``weights`` where given, else ``config.weights``;
    times the speed gate ``1 - g + g * clip(v / target_speed, 0, 1)`` of the forward
    centre-of-mass velocity v when ``speed_gate`` g is on; and times ``1 - foothold x
    hanging`` (at least 0) for the count of ``hanging`` soles (:func:`hanging_soles`) when
    ``foothold`` is set. The last three are training's (``plaid.task.shaping``)."""
    w = weights or config.weights
    total = sum(getattr(w, name) * value for name, value in terms.items())
    if speed_gate:
        if com_velocity is None:
            raise ValueError("training.speed_gate needs the forward centre-of-mass velocity")
        progress = np.clip(com_velocity / config.target_speed, 0.0, 1.0)
        total = total * (1.0 - speed_gate + speed_gate * progress)
    if foothold:
        if hanging is None:
            raise ValueError("training.foothold needs the count of hanging soles")
        total = total * np.clip(1.0 - foothold * hanging, 0.0, 1.0)
    return total
