"""The reference walk: a looping clip at 1 m/s, authored from foot paths and inverse kinematics.

The paper imitates a motion-capture walk; plaid ships none, so it authors its own:

* the hip (root) moves forward at the walking speed and bobs up and down, highest at mid-stance
  (as an inverted pendulum does);
* each ankle follows a foot path: planted on the ground during stance (a duty factor of 60%, so
  10% double support at each end), and during swing a minimum-jerk stride forward with a raised
  arc for toe clearance; the foot stays level;
* two-link inverse kinematics (thigh, shin) turns the ankle path into hip and knee angles, and
  the ankle angle keeps the foot level;
* the left leg is the right leg half a cycle later; the arms swing against the legs.

The joint curves are then fitted by a Fourier series per joint, so angles and angular velocities
are smooth, exactly periodic and available at any phase. Phase 0 is the right heel strike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from plaid.physics.biped import JOINTS, NUM_JOINTS


@dataclass(frozen=True)
class GaitConfig:
    """Parameters of the authored walk (defaults fit the 1.75 m biped of ``biped.xml``)."""

    speed: float = 1.0
    """Forward speed of the root (m/s)."""
    period: float = 1.1
    """Duration of one cycle, two steps (s): a cadence of 109 steps per minute and 0.55 m
    steps. 1.25 s (0.625 m steps) made a better gaps expert but a main job that fell on mixed
    terrain's inclines (docs/DECISIONS.md, "Gaps")."""
    duty: float = 0.6
    """Fraction of the cycle each foot is on the ground."""
    clearance: float = 0.08
    """Peak lift of the swing foot (m)."""
    hip_bob: float = 0.035
    """Amplitude of the hip's vertical motion (m)."""
    reach: float = 0.985
    """Largest hip-to-ankle distance, as a fraction of the leg's length."""
    thigh: float = 0.43
    """Hip to knee (m)."""
    shin: float = 0.43
    """Knee to ankle (m)."""
    ankle_height: float = 0.07
    """Ankle above the sole (m)."""
    lean: float = 0.0
    """Root pitch (rad, positive leans back)."""
    shoulder_swing: float = 0.25
    """Amplitude of the arm swing (rad)."""
    elbow: tuple[float, float] = (0.35, 0.1)
    """Elbow flexion: mean and amplitude (rad)."""
    harmonics: int = 24
    """Fourier harmonics per joint curve."""

    def __post_init__(self) -> None:
        for name in ("speed", "period", "thigh", "shin", "ankle_height"):
            if getattr(self, name) <= 0:
                raise ValueError(f"GaitConfig.{name} must be > 0, got {getattr(self, name)}")
        if not 0.5 < self.duty < 1.0:
            raise ValueError(f"GaitConfig.duty must be in (0.5, 1), got {self.duty}")
        if not 0.5 < self.reach < 1.0:
            raise ValueError(f"GaitConfig.reach must be in (0.5, 1), got {self.reach}")


def _min_jerk(u: np.ndarray) -> np.ndarray:
    return u**3 * (10 - 15 * u + 6 * u**2)


class ReferenceGait:
    """Joint angles, joint velocities and root motion of the looping walk at any phase.

    Phases are in cycles (any real number; the clip loops). Angle arrays are ``(n, 11)`` in
    :data:`plaid.physics.biped.JOINTS` order.
    """

    def __init__(self, config: GaitConfig = GaitConfig(), samples: int = 512):
        self.config = config
        self._samples = samples
        phase = np.arange(samples) / samples
        angles = self._keyframes(phase)
        spectrum = np.fft.rfft(angles, axis=0) / samples
        h = min(config.harmonics, samples // 2 - 1)
        self._k = np.arange(h + 1)
        # angles(phi) = sum_k a_k cos(2 pi k phi) + b_k sin(2 pi k phi)
        self._a = 2 * spectrum.real[: h + 1]
        self._b = -2 * spectrum.imag[: h + 1]
        self._a[0] /= 2

    # --- the authored motion, sampled ----------------------------------------------------------

    @property
    def period(self) -> float:
        return self.config.period

    @property
    def stride(self) -> float:
        """Distance the root travels per cycle (m)."""
        return self.config.speed * self.config.period

    @cached_property
    def hip_height(self) -> float:
        """Mean hip height (m): the highest for which the leg never over-reaches.

        With the ankle at ``(x, ankle_height + lift)`` and the hip at ``(0, h + bob)``, the leg
        reaches ``reach * (thigh + shin)`` when ``h = ankle_height + lift + sqrt(R^2 - x^2) - bob``;
        the lowest such ``h`` over the cycle keeps every phase within reach.
        """
        c = self.config
        phase = np.linspace(0.0, 1.0, 1001)
        x, lift = self._ankle_x_and_lift(phase)
        reach = c.reach * (c.thigh + c.shin)
        bob = c.hip_bob * np.cos(4 * math.pi * (phase - c.duty / 2))
        return float(np.min(c.ankle_height + lift + np.sqrt(reach**2 - x**2) - bob))

    def _ankle_x_and_lift(self, phase: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Right ankle: forward offset from the root, and height above the ground minus rest."""
        c = self.config
        phase = np.mod(phase, 1.0)
        stance = phase < c.duty
        u = np.clip((phase - c.duty) / (1 - c.duty), 0.0, 1.0)
        stride = c.speed * c.period
        # planted: the root walks past the foot; swing: the foot travels one stride, min-jerk
        stance_x = 0.5 * stride * c.duty - stride * phase
        swing_x = -0.5 * stride * c.duty + stride * _min_jerk(u) - stride * (phase - c.duty)
        x = np.where(stance, stance_x, swing_x)
        lift = np.where(stance, 0.0, c.clearance * np.sin(math.pi * u) ** 2)
        return x, lift

    def root_height(self, phase: np.ndarray) -> np.ndarray:
        """Height of the root (the hip joints) above flat ground (m)."""
        c = self.config
        return self.hip_height + c.hip_bob * np.cos(4 * math.pi * (np.asarray(phase) - c.duty / 2))

    def root_vertical_velocity(self, phase: np.ndarray) -> np.ndarray:
        c = self.config
        w = 4 * math.pi / c.period
        return -c.hip_bob * w * np.sin(4 * math.pi * (np.asarray(phase) - c.duty / 2))

    def ankle_path(self, phase: np.ndarray) -> np.ndarray:
        """The right ankle relative to the root, ``(n, 2)`` as (x, z)."""
        x, lift = self._ankle_x_and_lift(phase)
        z = self.config.ankle_height + lift - self.root_height(phase)
        return np.stack([x, z], axis=-1)

    def _leg(self, phase: np.ndarray) -> np.ndarray:
        """Right hip, knee, ankle angles by two-link inverse kinematics, ``(n, 3)``."""
        c = self.config
        target = self.ankle_path(phase)
        dist = np.hypot(target[:, 0], target[:, 1])
        cos_knee = (dist**2 - c.thigh**2 - c.shin**2) / (2 * c.thigh * c.shin)
        knee = -np.arccos(np.clip(cos_knee, -1.0, 1.0))
        # angles are counter-clockwise from hanging straight down
        hip = np.arctan2(target[:, 0], -target[:, 1]) - np.arctan2(
            c.shin * np.sin(knee), c.thigh + c.shin * np.cos(knee)
        )
        ankle = -(hip + knee)  # the foot stays level with the ground (hip is the thigh angle)
        return np.stack([hip, knee, ankle], axis=-1)

    def _keyframes(self, phase: np.ndarray) -> np.ndarray:
        c = self.config
        out = np.zeros((len(phase), NUM_JOINTS))
        col = {name: i for i, name in enumerate(JOINTS)}
        right = self._leg(phase)
        left = self._leg(phase + 0.5)
        for i, part in enumerate(("hip", "knee", "ankle")):
            out[:, col[f"right_{part}"]] = right[:, i] - (c.lean if part == "hip" else 0.0)
            out[:, col[f"left_{part}"]] = left[:, i] - (c.lean if part == "hip" else 0.0)
        swing = np.cos(2 * math.pi * phase)
        out[:, col["right_shoulder"]] = -c.shoulder_swing * swing - c.lean
        out[:, col["left_shoulder"]] = c.shoulder_swing * swing - c.lean
        out[:, col["right_elbow"]] = c.elbow[0] - c.elbow[1] * swing
        out[:, col["left_elbow"]] = c.elbow[0] + c.elbow[1] * swing
        out[:, col["neck"]] = -c.lean
        return out

    # --- the fitted, smooth clip ---------------------------------------------------------------

    def _basis(self, phase: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        arg = 2 * math.pi * np.outer(np.asarray(phase, dtype=np.float64).ravel(), self._k)
        return np.cos(arg), np.sin(arg)

    def joint_angles(self, phase: np.ndarray | float) -> np.ndarray:
        """Joint angles (rad) at ``phase``: ``(n, 11)``."""
        cos, sin = self._basis(phase)
        return cos @ self._a + sin @ self._b

    def joint_velocities(self, phase: np.ndarray | float) -> np.ndarray:
        """Joint angular velocities (rad/s) at ``phase``: ``(n, 11)``."""
        cos, sin = self._basis(phase)
        w = 2 * math.pi * self._k / self.period
        return (cos * w) @ self._b - (sin * w) @ self._a

    def root_pitch(self, phase: np.ndarray | float) -> np.ndarray:
        return np.full(np.shape(np.atleast_1d(phase)), self.config.lean)

    def qpos(self, phase: np.ndarray | float, x0: np.ndarray | float = 0.0,
             ground: np.ndarray | float = 0.0) -> np.ndarray:
        """Full coordinates ``(n, 14)``: root (x, z above ground, pitch) and the 11 joints.

        The root's x is ``x0`` (the clip is placed where the episode starts) and its height is
        the clip's above ``ground``. The root z here is the world height of the root; subtract
        the model's rest height to get MuJoCo's ``qpos``.
        """
        phase = np.atleast_1d(np.asarray(phase, dtype=np.float64))
        root = np.stack(
            [
                np.broadcast_to(x0, phase.shape).astype(np.float64),
                self.root_height(phase) + ground,
                self.root_pitch(phase),
            ],
            axis=-1,
        )
        return np.concatenate([root, self.joint_angles(phase)], axis=-1)

    def qvel(self, phase: np.ndarray | float) -> np.ndarray:
        """Full velocities ``(n, 14)``: root (forward, vertical, pitch rate) and the joints."""
        phase = np.atleast_1d(np.asarray(phase, dtype=np.float64))
        root = np.stack(
            [
                np.full(phase.shape, self.config.speed),
                self.root_vertical_velocity(phase),
                np.zeros(phase.shape),
            ],
            axis=-1,
        )
        return np.concatenate([root, self.joint_velocities(phase)], axis=-1)


def clip_body_kinematics(model, gait: ReferenceGait, samples: int = 240) -> np.ndarray:
    """The clip's bodies over one cycle, ``(samples, 12, 4)``: (x, z) relative to the root and
    the world (vx, vz) of each body's origin, at phases ``k / samples``, with the clip's own
    joint and root velocities (``gait.qvel``)."""
    import mujoco

    from plaid.physics.biped import BODIES

    data = mujoco.MjData(model)
    ids = [model.body(name).id for name in BODIES]
    rest = model.body_pos[ids[0]][2]
    phases = np.arange(samples) / samples
    out = np.empty((samples, len(ids), 4))
    vel = np.zeros(6)
    for k, (q, v) in enumerate(zip(gait.qpos(phases), gait.qvel(phases))):
        data.qpos[:] = q
        data.qpos[1] -= rest
        data.qvel[:] = v
        mujoco.mj_forward(model, data)
        out[k, :, :2] = (data.xpos[ids] - data.xpos[ids[0]])[:, [0, 2]]
        for b, body in enumerate(ids):
            mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_XBODY, body, vel, 0)
            out[k, b, 2:] = vel[[3, 5]]
    return out


class GaitTable:
    """The clip sampled densely over one cycle, for fast lookups in the env's step.

    Angles and velocities are linearly interpolated between ``samples`` phases; with 4096
    samples the angles are within 1e-5 rad of the fitted clip.
    """

    def __init__(self, gait: ReferenceGait, samples: int = 4096):
        self.gait = gait
        phase = np.arange(samples + 1) / samples
        # (samples + 1, 11, 2): angle and velocity, the last row repeating the first
        self._table = np.stack([gait.joint_angles(phase), gait.joint_velocities(phase)], -1)
        self._height = gait.root_height(phase)
        self._samples = samples

    def _weights(self, phase: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pos = np.mod(phase, 1.0) * self._samples
        i0 = np.minimum(pos.astype(np.intp), self._samples - 1)
        return i0, pos - i0

    def lookup(self, phase: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint angles ``(n, 11)``, joint velocities ``(n, 11)`` and root height ``(n,)``."""
        i0, w = self._weights(phase)
        t = self._table[i0] * (1 - w)[:, None, None] + self._table[i0 + 1] * w[:, None, None]
        h = self._height[i0] * (1 - w) + self._height[i0 + 1] * w
        return t[..., 0], t[..., 1], h
