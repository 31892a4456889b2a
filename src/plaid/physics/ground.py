"""The ground under the biped as boxes along the terrain's profile, laid around where it walks.

A terrain is a piecewise-linear profile ``z(x)`` (:mod:`plaid.physics.terrain`). MuJoCo can
collide with it as a height field (``ground: heightfield``, the default), or as boxes whose
top faces are the profile's straight pieces (``ground: boxes``). Both have the same surface,
but a 3 cm foot sphere on the height field touches both triangles of each 2.5 cm cell, so the
height field makes about twice the contacts, and a step on it costs 1.4x that on boxes
(``benchmarks/physics_options.py``; docs/DECISIONS.md).

A profile has up to one piece per sample (a slope changes every 10 cm), more than a model
should hold, so a model has a fixed number of boxes and they cover a window of the profile
around the biped: :func:`lay_boxes` lays the pieces within ``half_window`` of a point, and the
env lays them again before the biped comes within :data:`REACH` of the window's end. Moving a
static geom needs the world body's bounding-volume tree moved with it, which MuJoCo computes
once when it compiles; :func:`lay_boxes` recomputes it, so collisions see the boxes where they
are (tests compare every contact with a model compiled with the boxes there).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import mujoco
import numpy as np

GROUNDS = ("heightfield", "boxes")
BOX_NAME = "ground_{}"
HALF_WIDTH = 0.5
"""Half the ground's width (m, along y), as the height field's."""
THICKNESS = 1.0
"""How far each box reaches below its piece of the surface (m)."""
REACH = 2.0
"""How far from the root along x any of the biped's geoms can be (m): lying flat, the hands
stretched past the head reach 1.2 m and the toes 1.1 m; the rest is room for the root's
motion in a control step. A window is laid again before the root is closer to its end."""
HALF_WINDOW = 3.0
"""How far either side of the biped's root the boxes are laid (m)."""
SLOPE_TOLERANCE = 1e-7
"""Neighbouring pieces whose gradients differ by less than this are one piece."""


def polyline(x: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The corners of the piecewise-linear profile through the samples ``(x, z)``: the ends and
    every sample where the gradient changes (by :data:`SLOPE_TOLERANCE` or more)."""
    gradient = np.diff(z) / np.diff(x)
    bends = np.flatnonzero(np.abs(np.diff(gradient)) >= SLOPE_TOLERANCE) + 1
    keep = np.concatenate([[0], bends, [len(x) - 1]])
    return x[keep].copy(), z[keep].copy()


def add_boxes(spec: mujoco.MjSpec, count: int, x_min: float, length: float,
              rgba: list[float]) -> None:
    """Add ``count`` ground boxes to the world body of ``spec``, side by side along x over
    ``[x_min, x_min + length]`` (flat ground at z = 0), colliding as the height field did
    (contype 0, conaffinity 1). The compiled tree of their bounds is ordered along x, as every
    layout of :func:`lay_boxes` is, so that it stays tight when they move."""
    if count < 1:
        raise ValueError(f"ground_boxes must be >= 1, got {count}")
    step = length / count
    for k in range(count):
        spec.worldbody.add_geom(
            name=BOX_NAME.format(k), type=mujoco.mjtGeom.mjGEOM_BOX, contype=0, conaffinity=1,
            size=[step / 2, HALF_WIDTH, THICKNESS / 2],
            pos=[x_min + step * (k + 0.5), 0.0, -THICKNESS / 2], rgba=rgba)


@dataclass(frozen=True)
class BoxLayout:
    """Where a model's ground boxes are, and which of them each node of the world body's
    bounding-volume tree bounds."""

    boxes: slice  # the boxes' geom ids, in x order
    ranges: np.ndarray  # (2 * nodes,) each node's boxes [first, last + 1), node after node
    park_z: float  # where unused boxes go: far below any terrain

    @property
    def count(self) -> int:
        return self.boxes.stop - self.boxes.start

    @classmethod
    def of(cls, model: mujoco.MjModel, park_z: float) -> "BoxLayout":
        first = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, BOX_NAME.format(0))
        if first < 0:
            raise ValueError("the model has no ground boxes (build it with ground='boxes')")
        count = 1
        while mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, BOX_NAME.format(count)) \
                == first + count:
            count += 1
        # the world's tree comes first (its nodes from 0); each node bounds a run of boxes
        nodes = int(model.body_bvhnum[0])
        if model.body_bvhadr[0] != 0:
            raise ValueError("unexpected bounding-volume tree for the world body")
        ranges = np.zeros((nodes, 2), dtype=np.intp)
        for n in reversed(range(nodes)):  # children come after their parent
            geom = int(model.bvh_nodeid[n])
            if geom >= 0:
                if not first <= geom < first + count:
                    raise ValueError("the world body must hold the ground boxes and no other "
                                     "geom")
                ranges[n] = geom - first, geom - first + 1
            else:
                a, b = model.bvh_child[n]
                if a < 0 or b < 0 or ranges[a, 1] != ranges[b, 0]:
                    raise ValueError("unexpected bounding-volume tree for the world body")
                ranges[n] = ranges[a, 0], ranges[b, 1]
        if tuple(ranges[0]) != (0, count):
            raise ValueError("the world body's tree must bound every ground box")
        return cls(slice(first, first + count), ranges.ravel(), park_z)


def _window_rows(px: np.ndarray, centre: float, half_window: float) -> tuple[int, int]:
    """The first and one past the last piece of the polyline with corners ``px`` that reach
    into ``centre +- half_window`` (at least one piece)."""
    first = max(int(np.searchsorted(px, centre - half_window, side="right")) - 1, 0)
    last = min(int(np.searchsorted(px, centre + half_window, side="left")), len(px) - 1)
    return first, max(last, first + 1)


def pieces_needed(px: np.ndarray, half_window: float = HALF_WINDOW) -> int:
    """The most pieces of the polyline with corners ``px`` that reach into one window of
    ``half_window`` either side of a point: the boxes a model needs to lay it anywhere (each
    window's pieces change only where its edges pass a corner, so the windows ending just past
    each corner are every case)."""
    eps = 1e-9
    centres = np.concatenate([px - half_window - eps, px - half_window + eps,
                              px + half_window - eps, px + half_window + eps])
    first = np.maximum(np.searchsorted(px, centres - half_window, side="right") - 1, 0)
    last = np.minimum(np.searchsorted(px, centres + half_window, side="left"), len(px) - 1)
    return int((np.maximum(last, first + 1) - first).max())


def window(px: np.ndarray, pz: np.ndarray, centre: float, half_window: float
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The pieces of the polyline ``(px, pz)`` that reach into ``centre +- half_window``: their
    start and end points ``(x0, z0, x1, z1)``."""
    first, last = _window_rows(px, centre, half_window)
    return px[first:last], pz[first:last], px[first + 1:last + 1], pz[first + 1:last + 1]


@dataclass(frozen=True)
class Pieces:
    """The box of each straight piece of a polyline, computed once per terrain: a relay of the
    window (:func:`lay_boxes`) copies rows of these instead of computing them again."""

    half: np.ndarray  # (P, 3) each box's half sizes
    pos: np.ndarray  # (P, 3) its centre
    quat: np.ndarray  # (P, 4) its orientation
    rbound: np.ndarray  # (P,) its bounding sphere's radius
    low: np.ndarray  # (P, 3) its world-frame bounds
    high: np.ndarray  # (P, 3)

    @property
    def count(self) -> int:
        return len(self.half)


def _boxes(x0: np.ndarray, z0: np.ndarray, x1: np.ndarray, z1: np.ndarray, cos: np.ndarray,
           sin: np.ndarray, half: np.ndarray, pos: np.ndarray) -> tuple[np.ndarray, ...]:
    """Fill ``cos``, ``sin``, ``half`` and ``pos`` (rows ``[:n]``, ``n = len(x0)``) with the
    boxes of the pieces ``(x0, z0) -> (x1, z1)``, and return every row's quaternion, bounding
    radius and world-frame bounds. Rows past ``n`` keep what the caller put there."""
    n = len(x0)
    length = np.hypot(x1 - x0, z1 - z0)
    cos[:n], sin[:n] = (x1 - x0) / length, (z1 - z0) / length
    half[:n, 0] = length / 2
    # each box's top face is its piece: its centre half a thickness under the piece's middle,
    # along the piece's upward normal (-sin, cos)
    pos[:n, 0] = 0.5 * (x0 + x1) + sin[:n] * (THICKNESS / 2)
    pos[:n, 2] = 0.5 * (z0 + z1) - cos[:n] * (THICKNESS / 2)
    # a turn about y by -angle takes the box's x axis to the piece's direction (cos, 0, sin):
    # the quaternion (cos(angle / 2), 0, -sin(angle / 2), 0), from the half-angle formulas
    quat = np.zeros((len(cos), 4))
    quat[:, 0] = np.sqrt((1 + cos) / 2)
    quat[:, 2] = -np.sign(sin) * np.sqrt((1 - cos) / 2)
    rbound = np.sqrt((half * half).sum(axis=1))
    c, s = np.abs(cos), np.abs(sin)
    extent = np.stack([c * half[:, 0] + s * half[:, 2], half[:, 1],
                       s * half[:, 0] + c * half[:, 2]], axis=1)
    return quat, rbound, pos - extent, pos + extent


def _unit_boxes(count: int) -> tuple[np.ndarray, ...]:
    """``cos``, ``sin``, ``half`` and ``pos`` of ``count`` level boxes of half size
    (HALF_WIDTH, HALF_WIDTH, THICKNESS / 2) at the origin: a parked box's, before it is
    moved."""
    half = np.empty((count, 3))
    half[:, 0], half[:, 1], half[:, 2] = HALF_WIDTH, HALF_WIDTH, THICKNESS / 2
    return np.ones(count), np.zeros(count), half, np.zeros((count, 3))


def box_pieces(px: np.ndarray, pz: np.ndarray) -> Pieces:
    """The boxes of every straight piece of the polyline through the corners ``(px, pz)``."""
    cos, sin, half, pos = _unit_boxes(len(px) - 1)
    quat, rbound, low, high = _boxes(px[:-1], pz[:-1], px[1:], pz[1:], cos, sin, half, pos)
    return Pieces(half, pos, quat, rbound, low, high)


@functools.lru_cache(maxsize=8)
def _parked(count: int) -> tuple[np.ndarray, ...]:
    """What ``count`` parked boxes have whatever their position, as :func:`_boxes` computes
    it for level boxes (no pieces): half sizes, quaternion, bounding radius, and the extent of
    their world-frame bounds either side of the centre (the bounds of a box at the origin)."""
    cos, sin, half, pos = _unit_boxes(count)
    none = pos[:0, 0]
    quat, rbound, _, extent = _boxes(none, none, none, none, cos, sin, half, pos)
    for a in (half, quat, rbound, extent):
        a.flags.writeable = False
    return half, quat, rbound, extent


def lay_boxes(model: mujoco.MjModel, layout: BoxLayout, px: np.ndarray, pz: np.ndarray,
              centre: float, half_window: float, pieces: Pieces | None = None) -> int:
    """Lay ``model``'s ground boxes on the pieces of the polyline ``(px, pz)`` within
    ``half_window`` of ``centre`` (the rest parked far below), and recompute the world body's
    bounding-volume tree. ``pieces``: the polyline's :func:`box_pieces`, if the caller keeps
    them (else computed here). Returns the number of pieces laid."""
    first, last = _window_rows(px, centre, half_window)
    n, count = last - first, layout.count
    if n > count:
        raise ValueError(
            f"the terrain has {n} straight pieces within {half_window} m of x = {centre:.2f}, "
            f"more than the model's {count} ground boxes: raise env.ground_boxes to {n} or more")
    if pieces is None:
        pieces = box_pieces(px[first:last + 1], pz[first:last + 1])
        first, last = 0, n
    half_p, quat_p, rbound_p, extent = _parked(count)
    half, quat, rbound = half_p.copy(), quat_p.copy(), rbound_p.copy()
    pos = np.empty((count, 3))
    pos[:, 0], pos[:, 1], pos[:, 2] = centre, 0.0, layout.park_z
    low = np.empty((count + 1, 3))  # a row past the end lets every range's end index the rows
    high = np.empty((count + 1, 3))
    low[count] = high[count] = 0.0
    low[:count], high[:count] = pos - extent, pos + extent
    rows = slice(first, last)
    half[:n], pos[:n], quat[:n], rbound[:n] = (pieces.half[rows], pieces.pos[rows],
                                               pieces.quat[rows], pieces.rbound[rows])
    low[:n], high[:n] = pieces.low[rows], pieces.high[rows]
    boxes = layout.boxes
    model.geom_size[boxes] = half
    model.geom_pos[boxes] = pos
    model.geom_quat[boxes] = quat
    model.geom_aabb[boxes, 3:] = half
    model.geom_rbound[boxes] = rbound
    # the compiler marked boxes laid flat as turned as their body: kinematics would ignore quat
    model.geom_sameframe[boxes] = mujoco.mjtSameFrame.mjSAMEFRAME_NONE
    # the tree: each node bounds its boxes' world-frame bounds
    lo = np.minimum.reduceat(low, layout.ranges)[::2]
    hi = np.maximum.reduceat(high, layout.ranges)[::2]
    model.bvh_aabb[:len(lo)] = np.concatenate([(lo + hi) / 2, (hi - lo) / 2], axis=1)
    return n


class BoxGrounds:
    """The ground boxes of a batch's models: each env's polyline, and where its boxes are laid.

    :meth:`set_profile` gives an env a terrain and lays its boxes around a point;
    :meth:`follow` lays again the boxes of every env whose root has come within :data:`REACH`
    of its window's end. After either, the batch needs the models again
    (``BatchPhysics.update_models``)."""

    def __init__(self, models: list[mujoco.MjModel], park_z: float,
                 half_window: float = HALF_WINDOW):
        if not half_window > REACH:
            raise ValueError(f"half_window must be > REACH ({REACH} m), got {half_window}")
        self.models = models
        self.layout = BoxLayout.of(models[0], park_z)
        self.half_window = float(half_window)
        n = len(models)
        self.lines: list[tuple[np.ndarray, np.ndarray]] = [(np.zeros(0), np.zeros(0))] * n
        self.pieces: list[Pieces | None] = [None] * n
        """Each env's :func:`box_pieces`, computed when it gets its terrain."""
        self.centres = np.zeros(n)
        """Where each env's window is centred (m along x)."""

    def set_profile(self, i: int, x: np.ndarray, heights: np.ndarray, centre: float) -> None:
        self.lines[i] = polyline(x, heights)
        self.pieces[i] = box_pieces(*self.lines[i])
        self.lay(i, centre)

    def lay(self, i: int, centre: float) -> None:
        px, pz = self.lines[i]
        lay_boxes(self.models[i], self.layout, px, pz, centre, self.half_window,
                  self.pieces[i])
        self.centres[i] = centre

    def follow(self, x: np.ndarray) -> bool:
        """Lay again, around ``x``, the boxes of each env whose root ``x`` is more than
        ``half_window - REACH`` from its window's centre. Returns whether any was laid."""
        moved = np.flatnonzero(np.abs(x - self.centres) > self.half_window - REACH)
        for i in moved:
            self.lay(int(i), float(x[i]))
        return len(moved) > 0
