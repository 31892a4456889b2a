"""The pd-biped: its MuJoCo model, the names of its parts and named access to its state.

The XML asset (``assets/biped.xml``) holds the character; this module sizes its ground (a terrain
height field, or boxes: :mod:`plaid.physics.ground`), sets the physics timestep and names what the rest of plaid reads: joints in actuator order,
bodies in tree order, the left/right mirror.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources

import mujoco
import numpy as np

from plaid.physics.terrain import TerrainGrid, TerrainProfile
from plaid.physics.ground import GROUNDS, HALF_WIDTH, add_boxes

#: The 11 actuated joints, in the order of ``qpos[3:]``, ``qvel[3:]``, ``ctrl`` and actions.
JOINTS: tuple[str, ...] = (
    "neck",
    "right_shoulder",
    "right_elbow",
    "left_shoulder",
    "left_elbow",
    "right_hip",
    "right_knee",
    "right_ankle",
    "left_hip",
    "left_knee",
    "left_ankle",
)
NUM_JOINTS = len(JOINTS)

#: The three unactuated root coordinates: ``qpos[:3]``.
ROOT_JOINTS: tuple[str, ...] = ("root_x", "root_z", "root_pitch")

#: The 12 bodies, in tree order (MuJoCo body ids 1..12).
BODIES: tuple[str, ...] = (
    "torso",
    "head",
    "right_upper_arm",
    "right_forearm",
    "left_upper_arm",
    "left_forearm",
    "right_thigh",
    "right_shin",
    "right_foot",
    "left_thigh",
    "left_shin",
    "left_foot",
)
NUM_BODIES = len(BODIES)

#: Bodies whose contact with the ground is a fall (the paper's and the released code's list).
FALL_BODIES: tuple[str, ...] = (
    "torso",
    "head",
    "right_thigh",
    "left_thigh",
    "right_upper_arm",
    "left_upper_arm",
    "right_forearm",
    "left_forearm",
)

#: End effectors scored by the reward: the bodies' origins, at the ankles and the elbows.
END_EFFECTORS: tuple[str, ...] = ("right_foot", "left_foot", "right_forearm", "left_forearm")

#: Torque limits (N m) from the paper, section 8.5, per joint in JOINTS order.
TORQUE_LIMITS = np.array([50, 100, 75, 100, 75, 150, 125, 100, 150, 125, 100], dtype=np.float64)


def _swap_side(name: str) -> str:
    if name.startswith("left_"):
        return "right_" + name[len("left_") :]
    if name.startswith("right_"):
        return "left_" + name[len("right_") :]
    return name


#: ``angles[MIRROR]`` swaps left and right joints.
MIRROR = np.array([JOINTS.index(_swap_side(j)) for j in JOINTS])
#: ``bodies[BODY_MIRROR]`` swaps left and right bodies.
BODY_MIRROR = np.array([BODIES.index(_swap_side(b)) for b in BODIES])


def joint_index(name: str) -> int:
    """Index of an actuated joint in actions, ``ctrl`` and ``qpos[3:]``."""
    try:
        return JOINTS.index(name)
    except ValueError:
        raise ValueError(f"unknown joint {name!r}; the joints are {', '.join(JOINTS)}") from None


def body_index(name: str) -> int:
    """Index of a body in BODIES (its MuJoCo body id is this + 1)."""
    try:
        return BODIES.index(name)
    except ValueError:
        raise ValueError(f"unknown body {name!r}; the bodies are {', '.join(BODIES)}") from None


def load_spec() -> mujoco.MjSpec:
    """The character's MjSpec, as authored in ``assets/biped.xml``."""
    xml = resources.files("plaid.physics").joinpath("assets/biped.xml").read_text()
    return mujoco.MjSpec.from_string(xml)


def build_model(grid: TerrainGrid, substeps: int, control_hz: float = 30.0,
                ground: str = "heightfield", ground_boxes: int = 72) -> mujoco.MjModel:
    """Compile the biped on flat ground sized for ``grid``.

    The physics timestep is ``1 / (control_hz * substeps)``, so that ``substeps`` physics steps
    make exactly one control step. ``ground`` is how the terrain collides: ``heightfield``, a
    height field over the whole grid (write a profile with :func:`write_terrain`), or
    ``boxes``, ``ground_boxes`` boxes laid along a window of the profile
    (:mod:`plaid.physics.ground`; lay them with :func:`plaid.physics.ground.lay_boxes`).
    """
    if substeps < 1:
        raise ValueError(f"substeps must be >= 1, got {substeps}")
    if control_hz <= 0:
        raise ValueError(f"control_hz must be > 0, got {control_hz}")
    if ground not in GROUNDS:
        raise ValueError(f"ground must be one of {', '.join(GROUNDS)}, got {ground!r}")
    spec = load_spec()
    spec.option.timestep = 1.0 / (control_hz * substeps)
    half_length = 0.5 * (grid.num_points - 1) * grid.dx
    geom = spec.geom("terrain")
    if ground == "boxes":
        rgba = list(geom.rgba)
        spec.delete(geom)
        spec.delete(spec.hfields[0])
        add_boxes(spec, ground_boxes, grid.x_min, 2 * half_length, rgba)
        return spec.compile()
    hfield = spec.hfields[0]
    hfield.nrow = 2
    hfield.ncol = grid.num_points
    hfield.size = [half_length, HALF_WIDTH, grid.z_max - grid.z_min, 0.1]
    # The compiler rescales elevation data to [0, 1]; any non-constant placeholder will do, the
    # real profile is written into the compiled model.
    placeholder = np.zeros(2 * grid.num_points)
    placeholder[-1] = 1.0
    hfield.userdata = placeholder
    geom.pos = [grid.x_min + half_length, 0.0, grid.z_min]
    model = spec.compile()
    write_terrain(model, TerrainProfile.flat(grid))
    return model


def write_terrain(model: mujoco.MjModel, profile: TerrainProfile) -> None:
    """Write a height profile into the model's height field (both of its rows)."""
    grid = profile.grid
    if model.nhfield == 0:
        raise ValueError("the model's ground is boxes, not a height field: lay them with "
                         "plaid.physics.ground.lay_boxes")
    if model.hfield_ncol[0] != grid.num_points:
        raise ValueError(
            f"terrain has {grid.num_points} points but the model's height field has "
            f"{model.hfield_ncol[0]}; build the model with the same TerrainGrid"
        )
    scaled = (profile.heights - grid.z_min) / (grid.z_max - grid.z_min)
    model.hfield_data[: grid.num_points] = scaled
    model.hfield_data[grid.num_points : 2 * grid.num_points] = scaled


@dataclass(frozen=True)
class BipedIndex:
    """Addresses of the biped's parts in a compiled model (named access, no magic numbers)."""

    joint_qpos: np.ndarray  # (11,) qpos address of each actuated joint
    joint_dof: np.ndarray  # (11,) qvel address of each actuated joint
    body_ids: np.ndarray  # (12,) MuJoCo body ids of BODIES
    body_mass: np.ndarray  # (12,) kg
    fall_sensor: np.ndarray  # (8,) sensordata address of each fall contact sensor
    end_effectors: np.ndarray  # (4,) indices into BODIES
    joint_range: np.ndarray  # (11, 2) rad
    total_mass: float
    sole_geoms: np.ndarray  # (4,) geom ids of the right heel, right toe, left heel, left toe
    sole_radius: float  # m, the radius of those spheres

    @classmethod
    def of(cls, model: mujoco.MjModel) -> "BipedIndex":
        joints = [model.joint(name) for name in JOINTS]
        ids = np.array([model.body(name).id for name in BODIES])
        sole = np.array([model.geom(f"{side}_{end}").id for side in ("right", "left")
                         for end in ("heel", "toe")])
        return cls(
            joint_qpos=np.array([j.qposadr[0] for j in joints]),
            joint_dof=np.array([j.dofadr[0] for j in joints]),
            body_ids=ids,
            body_mass=model.body_mass[ids].copy(),
            fall_sensor=np.array([model.sensor(f"fall_{b}").adr[0] for b in FALL_BODIES]),
            end_effectors=np.array([BODIES.index(b) for b in END_EFFECTORS]),
            joint_range=np.array([j.range for j in joints], dtype=np.float64),
            total_mass=float(model.body_mass[ids].sum()),
            sole_geoms=sole,
            sole_radius=float(model.geom_size[sole, 0].max()),
        )
