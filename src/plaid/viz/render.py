"""Headless side-view rendering of the pd-biped: the frames, and the reference walk to render.

Everything is drawn with matplotlib's Agg canvas (no display, no OpenGL): the terrain profile as
a filled polygon and every body geom of the biped projected onto the x-z plane (boxes as rotated
rectangles, capsules as rounded bars, spheres as circles). Far-side limbs (``left_*``, at
``y > 0``) are drawn darker and behind the trunk, near-side limbs (``right_*``) in front.

* :class:`SideView` renders one frame from ``qpos`` and a terrain profile, reusing its figure and
  artists between frames (about 3 ms a frame at 480x270, 15 ms at 1280x720, on one core).
* :func:`reference_qpos` plays the reference walk kinematically over a terrain.
* The geometry helpers (:func:`body_parts`, :func:`outline`, :func:`terrain_polygon` ...) are
  shared with :mod:`plaid.viz.files`, which writes animations, gait strips and the terrain
  gallery.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

from plaid.motion.reference import ReferenceGait
from plaid.physics.terrain import TerrainProfile

# --- colours (RGB in [0, 1]); the tests look for GROUND_COLOR and BODY_COLOR in frames ---------

SKY_COLOR = (0.93, 0.95, 0.98)
GROUND_COLOR = (0.45, 0.50, 0.45)
SURFACE_COLOR = (0.25, 0.30, 0.25)
BODY_COLOR = (0.85, 0.55, 0.35)
"""Near-side (``right_*``) limbs."""
TRUNK_COLOR = (0.75, 0.48, 0.30)
"""Torso and head."""
FAR_COLOR = (0.50, 0.32, 0.20)
"""Far-side (``left_*``) limbs."""
EDGE_COLOR = (0.20, 0.12, 0.08)

_CAPSULE_SEGMENTS = 10  # points per rounded end of a capsule
_MIN_SPHERE_RADIUS = 0.035  # smaller spheres (the heel and toe contact points) are not drawn
_PIT_BRIDGE = 0.4  # m: pits narrower than this are bridged for the root height and the camera


def _rgb(color: Sequence[float]) -> np.ndarray:
    return np.asarray(color, dtype=np.float64)


def lighten(color: Sequence[float], amount: float) -> tuple[float, float, float]:
    """Blend ``color`` towards white by ``amount`` in [0, 1]."""
    c = _rgb(color)
    return tuple(c + (1.0 - c) * amount)


@functools.cache
def _default_rest_height() -> float:
    from plaid.physics.biped import load_spec

    return float(load_spec().body("torso").pos[2])


def rest_height(model: mujoco.MjModel) -> float:
    """Height of the root body at ``qpos = 0`` (MuJoCo's ``qpos[1]`` is an offset from it)."""
    return float(model.body_pos[model.jnt_bodyid[0]][2])


def support_heights(profile: TerrainProfile, bridge: float = _PIT_BRIDGE) -> np.ndarray:
    """The profile with pits narrower than ``bridge`` metres filled in (a morphological closing).

    A closing keeps every monotone stretch (inclines, steps) exactly and only fills valleys
    narrower than the window, so a gap's 0.85 m deep pit does not pull the root or the camera
    down while the biped steps over it.
    """
    h = profile.heights
    k = max(1, int(round(bridge / profile.grid.dx))) | 1  # odd window
    if k == 1 or len(h) < k:
        return h.copy()
    pad = k // 2
    view = np.lib.stride_tricks.sliding_window_view
    dilated = view(np.pad(h, pad, mode="edge"), k).max(axis=-1)
    return view(np.pad(dilated, pad, mode="edge"), k).min(axis=-1)


# --- geometry: the biped's geoms projected onto x-z ------------------------------------------


@dataclass(frozen=True)
class Part:
    """A drawable body geom of the biped."""

    geom: int
    shape: str  # "box", "capsule" or "sphere"
    layer: int  # 0 far side, 1 trunk, 2 near side


def body_parts(model: mujoco.MjModel) -> list[Part]:
    """The drawable body geoms, ordered back to front."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    shapes = {
        int(mujoco.mjtGeom.mjGEOM_BOX): "box",
        int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
        int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
    }
    parts = []
    for g in range(model.ngeom):
        body = int(model.geom_bodyid[g])
        shape = shapes.get(int(model.geom_type[g]))
        if body == 0 or shape is None:
            continue  # the terrain and anything else on the world body
        if shape == "sphere" and model.geom_size[g][0] < _MIN_SPHERE_RADIUS:
            continue
        y = data.xpos[body][1]
        layer = 0 if y > 1e-6 else (2 if y < -1e-6 else 1)
        parts.append(Part(g, shape, layer))
    return sorted(parts, key=lambda p: p.layer)  # stable: tree order within a layer


_ARC = np.linspace(-0.5 * np.pi, 0.5 * np.pi, _CAPSULE_SEGMENTS)


def outline(model: mujoco.MjModel, data: mujoco.MjData, part: Part) -> np.ndarray:
    """The part's outline in x-z, ``(k, 2)``; for a sphere, ``[[cx, cz], [r, r]]``."""
    g = part.geom
    pos = data.geom_xpos[g][[0, 2]]
    rot = data.geom_xmat[g].reshape(3, 3)[np.ix_([0, 2], [0, 1, 2])]
    size = model.geom_size[g]
    if part.shape == "sphere":
        return np.array([pos, [size[0], size[0]]])
    if part.shape == "box":
        sx, sz = size[0], size[2]
        local = np.array([[-sx, 0, -sz], [sx, 0, -sz], [sx, 0, sz], [-sx, 0, sz]])
        return pos + local @ rot.T
    # capsule: axis along the local z, half-length size[1], radius size[0]
    axis = rot[:, 2] * size[1]
    a, b = pos - axis, pos + axis
    d = axis / max(np.linalg.norm(axis), 1e-12)
    n = np.array([-d[1], d[0]])
    r = size[0]
    cos, sin = np.cos(_ARC)[:, None], np.sin(_ARC)[:, None]
    end_b = b + r * (cos * d + sin * n)  # around b: from -n through d to +n
    end_a = a + r * (-cos * d - sin * n)  # around a: from +n through -d to -n
    return np.concatenate([end_b, end_a])


def part_color(part: Part) -> tuple[float, float, float]:
    return (FAR_COLOR, TRUNK_COLOR, BODY_COLOR)[part.layer]


def set_pose(model: mujoco.MjModel, data: mujoco.MjData, qpos: np.ndarray) -> None:
    qpos = np.asarray(qpos, dtype=np.float64)
    if qpos.shape != (model.nq,):
        raise ValueError(f"qpos must have shape ({model.nq},), got {qpos.shape}")
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)


def terrain_polygon(profile: TerrainProfile, x0: float, x1: float, bottom: float) -> np.ndarray:
    """The ground below the profile between x0 and x1, closed at height ``bottom``."""
    x = profile.grid.x
    i0 = max(0, int(np.searchsorted(x, x0)) - 1)
    i1 = min(len(x), int(np.searchsorted(x, x1)) + 1)
    xs = np.concatenate([[x0], x[i0:i1], [x1]])
    xs = np.clip(xs, x0, x1)
    zs = profile.height_at(xs)
    pts = np.empty((len(xs) + 2, 2))
    pts[:-2, 0], pts[:-2, 1] = xs, zs
    pts[-2] = (x1, bottom)
    pts[-1] = (x0, bottom)
    return pts


def distance_ticks(profile: TerrainProfile, x0: float, x1: float, length: float = 0.08
                    ) -> list[np.ndarray]:
    """Short marks below the surface every metre, so that motion reads against the ground."""
    xs = np.arange(np.ceil(x0), np.floor(x1) + 1.0)
    zs = profile.height_at(xs)
    return [np.array([[x, z], [x, z - length]]) for x, z in zip(xs, zs)]


# --- one frame -------------------------------------------------------------------------------


class SideView:
    """Side-view frames of one biped model: ``SideView(model).frame(qpos, profile)``.

    The window is ``window`` metres wide and follows the root (a little ahead of it), or stays
    centred on ``x_center`` if given; it keeps the ground about a quarter of the way up the
    frame, and the aspect ratio is 1:1. The figure and its artists are made once and updated
    for every frame.
    """

    def __init__(self, model: mujoco.MjModel, width: int = 480, height: int = 270,
                 window: float = 4.0, x_center: float | None = None, dpi: int = 100):
        if width < 16 or height < 16:
            raise ValueError(f"frame must be at least 16x16 pixels, got {width}x{height}")
        if window <= 0:
            raise ValueError(f"window must be > 0 m, got {window}")
        self.model = model
        self.data = mujoco.MjData(model)
        self.width, self.height, self.window = int(width), int(height), float(window)
        self.window_height = self.window * self.height / self.width
        self.x_center = x_center
        self._root_body = int(model.jnt_bodyid[0])
        self._parts = body_parts(model)
        self._profile: TerrainProfile | None = None
        self._support: np.ndarray | None = None

        # the 1e-3 keeps int(inches * dpi) from rounding a pixel away
        fig = Figure(figsize=((self.width + 1e-3) / dpi, (self.height + 1e-3) / dpi), dpi=dpi)
        fig.patch.set_facecolor(SKY_COLOR)
        self._canvas = FigureCanvasAgg(fig)
        ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
        ax.set_axis_off()
        ax.set_facecolor(SKY_COLOR)
        self._fig, self._ax = fig, ax
        # Figure points per metre, for line widths that scale with the window.
        self._pt_per_m = self.width / self.window * 72.0 / dpi
        self._ground = Polygon(np.zeros((3, 2)), closed=True, facecolor=GROUND_COLOR,
                               edgecolor=SURFACE_COLOR, linewidth=max(0.5, 0.02 * self._pt_per_m),
                               joinstyle="round", zorder=1)
        ax.add_patch(self._ground)
        self._ticks = LineCollection([], colors=[SURFACE_COLOR],
                                     linewidths=max(0.5, 0.015 * self._pt_per_m), zorder=1.5)
        ax.add_collection(self._ticks)
        edge = max(0.3, 0.008 * self._pt_per_m)
        self._artists = []
        for i, part in enumerate(self._parts):
            style = dict(facecolor=part_color(part), edgecolor=EDGE_COLOR, linewidth=edge,
                         zorder=2 + i)
            if part.shape == "sphere":
                artist = Circle((0.0, 0.0), 0.1, **style)
            else:
                artist = Polygon(np.zeros((3, 2)), closed=True, joinstyle="round", **style)
            ax.add_patch(artist)
            self._artists.append(artist)

    def _support_of(self, profile: TerrainProfile) -> np.ndarray:
        if profile is not self._profile:
            self._profile, self._support = profile, support_heights(profile)
        return self._support

    def camera(self, root_x: float, root_z: float, profile: TerrainProfile
               ) -> tuple[float, float, float, float]:
        """The window ``(x0, x1, z0, z1)`` for a root at ``(root_x, root_z)``."""
        center = root_x + 0.08 * self.window if self.x_center is None else self.x_center
        x0 = center - 0.5 * self.window
        x1 = x0 + self.window
        # the ground level: the bridged terrain averaged over 2 m around the root (smooth over
        # steps, exact on inclines), a quarter of the way up
        xs = (root_x if self.x_center is None else center) + np.linspace(-1.0, 1.0, 9)
        ground = float(np.interp(xs, profile.grid.x, self._support_of(profile)).mean())
        z0 = ground - 0.25 * self.window_height
        z1 = z0 + self.window_height
        if root_z + 0.95 > z1:  # keep the head in view (a jump or a launch)
            z0, z1 = root_z + 0.95 - self.window_height, root_z + 0.95
        elif root_z - 0.3 < z0:  # and the root (a fall into a pit)
            z0, z1 = root_z - 0.3, root_z - 0.3 + self.window_height
        return x0, x1, z0, z1

    def frame(self, qpos: np.ndarray, profile: TerrainProfile) -> np.ndarray:
        """The side view of the biped at ``qpos`` (MuJoCo's, ``(nq,)``) on ``profile``:
        ``(height, width, 3)`` uint8."""
        set_pose(self.model, self.data, qpos)
        root = self.data.xpos[self._root_body]
        x0, x1, z0, z1 = self.camera(float(root[0]), float(root[2]), profile)
        self._ground.set_xy(terrain_polygon(profile, x0 - 0.1, x1 + 0.1, z0 - 1.0))
        self._ticks.set_segments(distance_ticks(profile, x0, x1))
        for part, artist in zip(self._parts, self._artists):
            shape = outline(self.model, self.data, part)
            if part.shape == "sphere":
                artist.set_center(shape[0])
                artist.set_radius(shape[1, 0])
            else:
                artist.set_xy(shape)
        self._ax.set_xlim(x0, x1)
        self._ax.set_ylim(z0, z1)
        self._canvas.draw()
        rgba = np.asarray(self._canvas.buffer_rgba())
        return np.ascontiguousarray(rgba[: self.height, : self.width, :3])

    def frames(self, qpos_seq: np.ndarray, profile: TerrainProfile) -> list[np.ndarray]:
        return [self.frame(q, profile) for q in np.asarray(qpos_seq)]


# --- the reference walk ----------------------------------------------------------------------


def reference_qpos(gait: ReferenceGait, profile: TerrainProfile, seconds: float,
                   fps: float = 30, rest_height: float | None = None) -> np.ndarray:
    """MuJoCo ``qpos`` of a kinematic playback of the reference walk over ``profile``: ``(T, 14)``.

    Frame ``k`` is at ``t = k / fps`` for ``t < seconds``: the root at ``x = speed * t``, its
    height the clip's above the ground under it, the joints the clip's at phase
    ``t / gait.period``. ``rest_height`` is the root body's height at ``qpos = 0`` (0.93 m for
    ``biped.xml``, the default). The ground under the root bridges pits narrower than 0.4 m (see
    :func:`support_heights`): it is ``profile.height_at`` everywhere else, and over a gap the
    walk steps across instead of dropping 0.85 m into it.
    """
    if seconds <= 0 or fps <= 0:
        raise ValueError(f"seconds and fps must be > 0, got {seconds} and {fps}")
    if rest_height is None:
        rest_height = _default_rest_height()
    count = max(1, int(np.ceil(seconds * fps - 1e-9)))
    t = np.arange(count) / fps
    x = gait.config.speed * t
    ground = np.interp(x, profile.grid.x, support_heights(profile))
    qpos = gait.qpos(t / gait.period, x0=x, ground=ground)
    qpos[:, 1] -= rest_height
    return qpos
