"""N bipeds stepped together by ``mujoco.batch``, with named physics queries.

:class:`BatchPhysics` is the physics half of the vector env, after dm_control's Physics: it owns
the ``mujoco.batch.Batch`` (one ``MjModel`` per env, so each env has its own terrain height
field), binds its live arrays, and answers questions about the bipeds by name
(:meth:`body_kinematics`, :meth:`com_forward_velocity`, :meth:`fallen`, :meth:`step`'s physics
failures, ...). It knows nothing of the task: observations, reward, episodes and terrains are
``plaid.task`` and ``plaid.envs``.
"""

from __future__ import annotations

import copy
import mujoco
import mujoco.batch
import numpy as np

from plaid.physics.biped import TORQUE_LIMITS, BipedIndex


class BatchPhysics:
    """``num_envs`` copies of ``template`` (each its own model) in one persistent batch."""

    def __init__(self, template: mujoco.MjModel, num_envs: int, num_threads: int = 0,
                 max_joint_speed: float = 200.0):
        self.num_envs = int(num_envs)
        self.models = [copy.copy(template) for _ in range(self.num_envs)]
        self.index = BipedIndex.of(template)
        self.max_joint_speed = max_joint_speed
        self.batch = mujoco.batch.Batch(template, self.num_envs, num_threads, persistent=True)
        self.batch.set_models(self.models)
        b = self.batch
        #: live (num_envs, ...) views of the batch's arrays: writing them writes the physics
        self.qpos, self.qvel, self.ctrl = b.bind("qpos"), b.bind("qvel"), b.bind("ctrl")
        self._xpos, self._xipos = b.bind("xpos"), b.bind("xipos")
        self._cvel, self._com = b.bind("cvel"), b.bind("subtree_com")
        self._sensordata, self._force = b.bind("sensordata"), b.bind("actuator_force")
        self._geom_xpos = b.bind("geom_xpos")
        ids = self.index.body_ids
        if not (np.diff(ids) == 1).all():
            raise ValueError("the biped's bodies must be MuJoCo bodies 1..12 in BODIES order")
        self._bodies = slice(int(ids[0]), int(ids[-1]) + 1)  # a view, never a copy
        self._root_body = int(ids[0])
        self._mass_frac = self.index.body_mass / self.index.total_mass
        self.rest_height = float(template.body_pos[self._root_body][2])
        """Height of the root above the model's origin in the model's own pose (m)."""
        self._warnings = np.zeros(self.num_envs, dtype=np.int64)

    # --- changing the models and the state ----------------------------------------------------

    def update_models(self) -> None:
        """Hand the batch the models again after their data (a height field) was rewritten."""
        self.batch.set_models(self.models)

    def reset(self, ids: np.ndarray) -> None:
        """Reset ``ids`` to their model's default state, computing nothing (the caller sets the
        state next)."""
        self.batch.reset(ids, stage=mujoco.mjtStage.mjSTAGE_NONE)

    def start_warning_counts(self, ids: np.ndarray | None = None) -> None:
        """The warnings so far become ``ids``'s baseline (all envs by default): only new ones
        count as failures."""
        counts = self.warning_counts()
        if ids is None:
            self._warnings = counts
        else:
            self._warnings[ids] = counts[ids]

    def warning_counts(self) -> np.ndarray:
        """Total MuJoCo warnings each env has raised since its reset; ``warning`` is
        ``(n, mjNWARNING, 2)`` holding (lastinfo, number)."""
        return self.batch.warning[..., 1].sum(axis=-1)

    @property
    def state(self) -> np.ndarray:
        """Every env's full physics state (``mjSTATE_FULLPHYSICS``), writable."""
        return self.batch.state

    def forward(self) -> None:
        """Recompute positions and velocities from the state (after :attr:`state` is set)."""
        self.batch.forward(stage=mujoco.mjtStage.mjSTAGE_VEL)

    # --- stepping ------------------------------------------------------------------------------

    def step(self, substeps: int, ids: np.ndarray | None = None) -> np.ndarray:
        """``substeps`` physics steps of every env (or of ``ids`` only: the others keep their
        state) with the current controls. Returns which envs failed: a MuJoCo error or a new
        warning, a non-finite state, or a joint or root speed above ``max_joint_speed``. A
        failed env's state is made finite (velocities 0) so that queries stay finite; it needs
        a reset."""
        failed = np.zeros(self.num_envs, dtype=bool)
        try:
            self.batch.step(ids, nstep=substeps, stage=mujoco.mjtStage.mjSTAGE_VEL)
        except mujoco.batch.SimulationError as err:
            failed[err.ids] = True
        qpos, qvel = self.qpos, self.qvel
        warnings = self.warning_counts()
        failed |= warnings > self._warnings
        self._warnings = warnings
        failed |= ~np.isfinite(qpos).all(axis=1) | ~np.isfinite(qvel).all(axis=1)
        failed |= np.abs(qvel).max(axis=1) > self.max_joint_speed
        if failed.any():
            qpos[failed] = np.nan_to_num(qpos[failed], posinf=0.0, neginf=0.0)
            qvel[failed] = 0.0
        return failed

    # --- queries -------------------------------------------------------------------------------

    def body_kinematics(self, ids: np.ndarray | slice = slice(None)
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per body of ``ids``: position (x, z), linear velocity of its origin and of its centre
        of mass, each ``(n, 12, 2)``.

        MuJoCo's ``cvel`` is each body's spatial velocity (rotation, translation) at the root's
        subtree centre of mass c; a point p of the body moves at ``lin + w x (p - c)``, and in
        the x-z plane ``w = (0, wy, 0)`` gives ``(lin_x + wy r_z, lin_z - wy r_x)``.
        """
        xpos = self._xpos[ids, self._bodies]
        cvel = self._cvel[ids, self._bodies]
        com = self._com[ids, self._root_body][:, None, :]
        wy, lin = cvel[..., 1], cvel[..., 3:]

        def at(points: np.ndarray) -> np.ndarray:  # only the x and z of r = points - com
            v = np.empty(points.shape[:-1] + (2,))
            v[..., 0] = lin[..., 0] + wy * (points[..., 2] - com[..., 2])
            v[..., 1] = lin[..., 2] - wy * (points[..., 0] - com[..., 0])
            return v

        return xpos[..., ::2], at(xpos), at(self._xipos[ids, self._bodies])

    def com_forward_velocity(self, com_velocities: np.ndarray) -> np.ndarray:
        """The whole body's forward centre-of-mass velocity from the bodies' ``(n, 12, 2)``
        centre-of-mass velocities (:meth:`body_kinematics`'s third)."""
        # a sum along each row, not a matmul: the same numbers in a batch of any size
        return (com_velocities[..., 0] * self._mass_frac).sum(axis=-1)

    def sole_points(self) -> np.ndarray:
        """Centres (x, z) of each foot's heel and toe spheres, the only geoms of a foot that
        touch the ground: ``(n, 4, 2)``, right heel, right toe, left heel, left toe."""
        return self._geom_xpos[:, self.index.sole_geoms][..., ::2]

    def fallen(self) -> np.ndarray:
        """Envs where the ground touches a body other than the feet (the paper's fall)."""
        return self._sensordata[:, self.index.fall_sensor].max(axis=1) > 0

    def root_x(self) -> np.ndarray:
        """Forward position of the root (m), a live view."""
        return self.qpos[:, 0]

    def joint_angles(self) -> np.ndarray:
        return self.qpos[:, self.index.joint_qpos]

    def joint_velocities(self) -> np.ndarray:
        return self.qvel[:, self.index.joint_dof]

    def torque_fraction(self) -> np.ndarray:
        """Each actuator's torque over its limit, ``(n, 11)``."""
        return self._force / TORQUE_LIMITS
