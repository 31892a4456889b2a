"""N bipeds, each on its own terrain, stepped together with ``mujoco.batch`` on all cores.

:class:`BipedVectorEnv` follows Gymnasium's ``VectorEnv`` API with same-step autoreset: when an
episode ends, ``step`` returns the first observation of the next episode, and the last
observation of the one that ended is in ``info["final_obs"]`` (rows where
``info["_final_obs"]`` is true), and its return and length in ``info["ended_episode"]`` (rows
where ``info["_ended_episode"]``). With ``autoreset=False`` (evaluation) an env whose episode has
ended stays as it ended until :meth:`reset`: it is no longer stepped (its physics costs nothing),
and it returns its last observation, reward 0 and neither terminated nor truncated.

Every env has its own ``MjModel``, so each has its own terrain height field; a new terrain is
drawn from the env's own seeded generator at every reset. Episodes start at a random phase of
the reference clip in the clip's pose and velocity (reference state initialisation), end on a
fall (terminated), at the time limit or the end of the terrain (truncated). A physics failure
(MuJoCo error or warning, non-finite state) ends that env's episode with
``info["physics_error"]`` set and counts in :attr:`physics_errors`; the others go on.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Sequence

import gymnasium as gym
import mujoco
import mujoco.batch
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv

from plaid.compat import upgrade_env_state
from plaid.envs.config import EnvConfig
from plaid.envs.reset import ReferenceStart, reset_ids, start_phases
from plaid.limits import MAX_NUM_ENVS
from plaid.envs.terrain_bank import TerrainBank, ground_boxes
from plaid.envs.termination import Ends, Termination
from plaid.motion.reference import GaitTable, ReferenceGait
from plaid.physics.batch import BatchPhysics
from plaid.physics.biped import NUM_JOINTS, build_model
from plaid.physics.terrain import TerrainProfile
from plaid.task import observations as obs_layout
from plaid.task.reward import hanging_soles, imitation_terms, total_reward


class BipedVectorEnv(VectorEnv):
    """``num_envs`` bipeds on the terrain(s) of ``config``, stepped in parallel.

    - ``config``: the task (terrain, action mode, reward, episode rules; docs/MODEL.md).
    - ``terrains_per_env``: a terrain for each env (a multi-task batch), instead of
      ``config.terrain`` for all; ``config.terrain_params`` apply to ``config.terrain`` only.
    - ``num_threads``: the physics' threads (0: every core).
    - ``seed``, ``seed_keys``: env i draws its terrains and starts from ``SeedSequence(seed)``'s
      child ``seed_keys[i]`` (default i); :meth:`reset` with a seed seeds them again.
    - ``autoreset``: Gymnasium's ``SAME_STEP`` autoreset (True, for training) or none
      (``DISABLED``: an ended env waits, unstepped, for :meth:`reset`; for evaluation).
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int,
        config: EnvConfig = EnvConfig(),
        terrains_per_env: Sequence[str] | None = None,
        num_threads: int = 0,
        seed: int | None = None,
        seed_keys: Sequence[int] | None = None,
        autoreset: bool = True,
    ):
        if not isinstance(num_envs, (int, np.integer)) or not 1 <= num_envs <= MAX_NUM_ENVS:
            raise ValueError(f"num_envs must be an integer in [1, {MAX_NUM_ENVS}], got "
                             f"{num_envs!r}")
        self.num_envs = int(num_envs)
        if seed_keys is not None and len(seed_keys) != self.num_envs:
            raise ValueError(f"seed_keys has {len(seed_keys)} entries for {num_envs} envs")
        self.autoreset = bool(autoreset)
        """Whether an ended episode is followed by the next at once (training) or the env stays
        as it ended until :meth:`reset` (evaluation)."""
        if not self.autoreset:  # what Gymnasium's wrappers read
            self.metadata = {**self.metadata, "autoreset_mode": AutoresetMode.DISABLED}
        self._ended = np.zeros(self.num_envs, dtype=bool)
        self.config = config
        names = list(terrains_per_env) if terrains_per_env is not None else [config.terrain]
        if terrains_per_env is not None and len(names) != num_envs:
            raise ValueError(f"terrains_per_env has {len(names)} entries for {num_envs} envs")
        self.terrains = tuple(names) if terrains_per_env is not None else tuple(names) * num_envs

        self.single_observation_space = gym.spaces.Box(-np.inf, np.inf, (obs_layout.OBS_SIZE,),
                                                       np.float32)
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, (NUM_JOINTS,), np.float32)
        batch_space = gym.vector.utils.batch_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)

        template = build_model(config.grid, config.substeps, config.control_hz, config.ground,
                               ground_boxes(config, self.terrains))
        self.physics = BatchPhysics(template, self.num_envs, num_threads,
                                    config.max_joint_speed)
        self.bank = TerrainBank(config, self.terrains, self.physics,
                                tuple(range(self.num_envs)) if seed_keys is None else seed_keys)
        """Each env's terrain, level and generator (``plaid.envs.terrain_bank``)."""
        self.index = self.physics.index
        self.gait = ReferenceGait(config.gait)
        self._gait_table = GaitTable(self.gait)
        self._ends = Termination(config, self.num_envs)
        """The episode ends and the stall windows (``plaid.envs.termination``)."""

        low, high = self.index.joint_range[:, 0], self.index.joint_range[:, 1]
        self._ctrl_mid, self._ctrl_half = 0.5 * (low + high), 0.5 * (high - low)
        self._ctrl_low, self._ctrl_high = low, high
        self._start = ReferenceStart(self.gait, self._gait_table, low, high)
        """Reference state initialisation and the clip's bodies (``plaid.envs.reset``)."""

        self._steps = np.zeros(self.num_envs, dtype=np.int64)
        self._phase0 = np.zeros(self.num_envs)
        self._returns = np.zeros(self.num_envs)
        self._obs = np.zeros((self.num_envs, obs_layout.OBS_SIZE), dtype=np.float64)
        self.physics_errors = 0
        self.bank.seed(seed)

    @property
    def levels(self) -> np.ndarray:
        """Each env's terrain difficulty in [0, 1] (1 when the curriculum is off)."""
        return self.bank.levels

    @property
    def profiles(self) -> list[TerrainProfile]:
        """Each env's terrain."""
        return self.bank.profiles

    def terrains_under_roots(self) -> list[str]:
        """The terrain under each biped's root: a piece's on ``mixed`` (distillation's labels)."""
        return self.bank.terrains_under(self.physics.root_x())

    @property
    def batch(self) -> mujoco.batch.Batch:
        """The ``mujoco.batch.Batch`` that steps the bipeds (``physics.batch``)."""
        return self.physics.batch

    @property
    def models(self) -> list[mujoco.MjModel]:
        """Each env's own ``MjModel`` (``physics.models``)."""
        return self.physics.models

    # --- resets --------------------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """New episodes for every env, or for those of ``options["reset_mask"]`` (a boolean
        ``(num_envs,)``, Gymnasium's partial reset; the others go on as they were). Returns every
        env's observations and an empty info.

        ``seed`` (an int) seeds the envs reset: env i draws from ``SeedSequence(seed)``'s child
        ``seed_keys[i]``, so it gets the same terrains and starts whichever others reset with
        it, and with the curriculum on its level goes back to ``curriculum.start``. Without a
        seed the generators and levels continue. A full reset also sets :attr:`physics_errors`
        back to 0."""
        if self.physics is None:
            raise RuntimeError("the env is closed; make a new one")
        ids, full = reset_ids(self.num_envs, seed, options)
        if seed is not None:
            self.bank.restart(seed, ids)
        if full:
            self.physics_errors = 0
        self._ended[ids] = False
        if len(ids):
            self._reset_envs(ids)
        return self._obs.astype(np.float32), {}

    def _reset_envs(self, ids: np.ndarray) -> None:
        self.bank.draw(ids)
        phase = start_phases(self.bank.rngs, ids, self.config.random_start_phase)
        self._phase0[ids] = phase
        self._steps[ids] = 0
        self._returns[ids] = 0.0
        self._ends.start(ids)
        ground = self.bank.ground(ids, np.zeros(len(ids)))
        self._observe(ids, *self._start.apply(self.physics, ids, phase, ground))

    # --- state -------------------------------------------------------------------------------

    def phase(self, ids: np.ndarray | slice = slice(None)) -> np.ndarray:
        """Clip phase of each env, in cycles (unwrapped)."""
        return self._phase0[ids] + self._steps[ids] * self.config.control_dt / self.gait.period

    def _observe(self, ids, pos: np.ndarray, body_vel: np.ndarray) -> None:
        grid = self.config.grid
        root = pos[:, 0]
        samples = obs_layout.sample_heights(
            self.bank.heights, ids, grid.x_min, grid.dx,
            np.concatenate([root[:, :1], root[:, :1] + obs_layout.TERRAIN_OFFSETS], axis=1),
        )
        out = self._obs if isinstance(ids, slice) else np.empty((len(root), obs_layout.OBS_SIZE))
        obs_layout.observe(out[ids] if isinstance(ids, slice) else out, root, pos, body_vel,
                           self.phase(ids), samples[:, 1:], samples[:, 0])
        if not isinstance(ids, slice):
            self._obs[ids] = out

    # --- stepping ------------------------------------------------------------------------------

    def reference_actions(self) -> np.ndarray:
        """``(n, 11)``: the action that sets every env's PD targets to the clip's pose at its
        current phase: that pose in [-1, 1] of each joint's range (absolute actions; clipped to
        the box), or zero (residual actions)."""
        if self.config.action_mode == "residual":
            return np.zeros((self.num_envs, NUM_JOINTS))
        ref, _, _ = self._gait_table.lookup(self.phase())
        return np.clip((ref - self._ctrl_mid) / self._ctrl_half, -1.0, 1.0)

    def _targets(self, actions: np.ndarray) -> np.ndarray:
        if self.config.action_mode == "absolute":
            return self._ctrl_mid + self._ctrl_half * actions
        ref, _, _ = self._gait_table.lookup(self.phase())
        return np.clip(ref + self.config.residual_scale * actions, self._ctrl_low,
                       self._ctrl_high)

    def step(self, actions: np.ndarray):
        """One control step of every env (``actions``: ``(num_envs, 11)``, clipped to [-1, 1],
        ``info["actions_clipped"]`` counting the clipped numbers per env): observations,
        rewards, terminated, truncated and info (the keys in docs/MODEL.md)."""
        actions = self._checked(actions)
        physics = self.physics
        physics.ctrl[:] = self._targets(np.clip(actions, -1.0, 1.0))
        active = ~self._ended  # all True with autoreset
        stepped = None if active.all() else np.flatnonzero(active)
        failed = physics.step(self.config.substeps, stepped) & active
        self._steps += active
        fallen = physics.fallen() & active
        pos, body_vel, com_vel = physics.body_kinematics()
        self._observe(slice(None), pos, body_vel)
        terms, com_forward = self._imitation(pos, com_vel)
        x = physics.root_x()
        self.bank.follow(x)
        ends = self._ends.decide(x, pos, self._steps, self.bank.surface, fallen, failed, active)
        reward, hanging = self._reward(terms, com_forward, ends.terminated, active)
        self._returns += reward
        self.physics_errors += int(failed.sum())
        info = self._info(terms, ends, hanging, x)
        out_obs = self._obs.astype(np.float32)
        done = ends.terminated | ends.truncated
        if done.any():
            self._end_episodes(done, ends.terminated, x, out_obs, info)
        info["level"], info["actions_clipped"] = self.levels.copy(), (abs(actions) > 1).sum(1)
        return out_obs, reward, ends.terminated, ends.truncated, info

    def _checked(self, actions: np.ndarray) -> np.ndarray:
        """``actions`` as float64, or an error for a closed env or actions of another shape or
        not finite."""
        if self.physics is None:
            raise RuntimeError("the env is closed; make a new one")
        actions = np.asarray(actions, dtype=np.float64)
        if actions.shape != (self.num_envs, NUM_JOINTS):
            raise ValueError(f"actions must have shape (num_envs, {NUM_JOINTS}) = "
                             f"({self.num_envs}, {NUM_JOINTS}), got {actions.shape}")
        if not np.isfinite(actions).all():
            raise ValueError("actions must be finite; got NaN or inf")
        return actions

    def _imitation(self, pos: np.ndarray, com_vel: np.ndarray
                   ) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """The imitation terms of every env's step (after :meth:`_observe`) and its forward
        centre-of-mass velocity."""
        frac_phase = np.mod(self.phase(), 1.0)
        com_forward = self.physics.com_forward_velocity(com_vel)
        terms = imitation_terms(self.config.reward, self.physics,
                                self._gait_table.lookup(frac_phase),
                                self._start.bodies(frac_phase), pos, com_forward,
                                root_height=self._obs[:, 0])
        return terms, com_forward

    def _reward(self, terms: dict[str, np.ndarray], com_forward: np.ndarray,
                terminated: np.ndarray, active: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray | None]:
        """Every env's reward (0 when terminated or not stepped) and, with foothold shaping,
        its soles that hang over nothing."""
        hanging, shaping, grid = None, self.config.training, self.config.grid
        if shaping.foothold:
            hanging = hanging_soles(self.physics.sole_points(), self.index.sole_radius,
                                    self.bank.heights, self.bank.surface, grid.x_min, grid.dx)
        total = total_reward(self.config.reward, terms, com_forward, hanging,
                             shaping.reward_weights, shaping.speed_gate, shaping.foothold)
        return np.where(terminated | ~active, 0.0, total), hanging

    def _info(self, terms: dict[str, np.ndarray], ends: Ends, hanging: np.ndarray | None,
              x: np.ndarray) -> dict[str, Any]:
        """The step's info: the reward's terms, how it ended, the failure count and root x."""
        info: dict[str, Any] = dict(terms)
        info.update(fallen=ends.fallen & ~ends.failed, physics_error=ends.failed,
                    stalled=ends.stalled, sunk=ends.sunk)
        if hanging is not None:
            info["hanging_soles"] = hanging
        info["physics_errors"] = self.physics_errors
        info["x"] = x.copy()  # root x at the end of the step, before any reset
        return info

    def _end_episodes(self, done: np.ndarray, terminated: np.ndarray, x: np.ndarray,
                      out_obs: np.ndarray, info: dict[str, Any]) -> None:
        """The episodes that are ``done``: their returns and lengths into ``info``, their
        next levels, and either a wait for :meth:`reset` or same-step autoreset: the ended
        envs' last observations into ``info``, new episodes, and those episodes' first
        observations into ``out_obs``."""
        info["ended_episode"] = {  # not "episode": Gymnasium's RecordEpisodeStatistics' key
            "r": np.where(done, self._returns, 0.0),
            "l": np.where(done, self._steps, 0),
            "_r": done,
            "_l": done,
        }
        info["_ended_episode"] = done
        self.bank.next_levels(done, terminated, x, self._steps * self.config.control_dt)
        if not self.autoreset:
            self._ended |= done
            return
        ids = np.flatnonzero(done)
        info["final_obs"] = np.where(done[:, None], out_obs, 0.0).astype(np.float32)
        info["_final_obs"] = done
        self._reset_envs(ids)
        out_obs[ids] = self._obs[ids]

    def get_state(self) -> dict[str, Any]:
        """Everything needed to continue exactly: physics, episodes, terrains, generators.

        Plain tensors, numbers, strings, lists and dicts (safe for ``torch.load(weights_only=True)``).
        """
        import torch

        return {
            "num_envs": self.num_envs,
            "terrains": list(self.terrains),
            "physics": torch.from_numpy(np.array(self.physics.state)),
            "phase0": torch.from_numpy(self._phase0.copy()),
            "steps": torch.from_numpy(self._steps.copy()),
            "returns": torch.from_numpy(self._returns.copy()),
            "stall_x": torch.from_numpy(self._ends.stall_x.copy()),
            "obs": torch.from_numpy(self._obs.copy()),
            "physics_errors": self.physics_errors,
            "ended": torch.from_numpy(self._ended.copy()),
            **self.bank.get_state(),
        }

    def set_state(self, state: dict[str, Any]) -> np.ndarray:
        """Restore :meth:`get_state`'s result (one an older plaid saved as
        :func:`plaid.compat.upgrade_env_state` reads it); returns the current observations."""
        state = upgrade_env_state(state)
        if state["num_envs"] != self.num_envs or list(state["terrains"]) != list(self.terrains):
            raise ValueError(
                f"env state is for {state['num_envs']} envs on {sorted(set(state['terrains']))}, "
                f"this env has {self.num_envs} on {sorted(set(self.terrains))}"
            )
        self.bank.check_state(state)
        self.physics.state[:] = state["physics"].numpy()
        self.bank.set_state(state)
        self.physics.state[:] = state["physics"].numpy()
        self._phase0[:] = state["phase0"].numpy()
        self._steps[:] = state["steps"].numpy()
        self._returns[:] = state["returns"].numpy()
        self._ends.stall_x[:] = state["stall_x"].numpy()
        self.physics_errors = int(state["physics_errors"])
        self._ended[:] = state["ended"].numpy() if state["ended"] is not None else False
        self.physics.forward()
        self.physics.start_warning_counts()
        if state["obs"] is not None:  # an env reset at the last step observes the clip's table
            self._obs[:] = state["obs"].numpy()
        else:  # a state saved before the observations were: observe the restored one
            self._observe(slice(None), *self.physics.body_kinematics()[:2])
        return self._obs.astype(np.float32)

    def close(self, **kwargs) -> None:
        """Frees the physics; a closed env can no longer be stepped or reset (closing it again
        is fine)."""
        self.physics = None  # type: ignore[assignment]
        self.closed = True

    # --- for rendering and tests ---------------------------------------------------------------

    def qpos(self) -> np.ndarray:
        """A copy of every env's coordinates ``(n, 14)`` (root x, root z offset, pitch, joints)."""
        return self.physics.qpos.copy()


def make_vector_env(num_envs: int, terrain: str = "flat", config: EnvConfig | None = None,
                    max_episode_steps: int | None = None, *, num_threads: int = 0,
                    seed: int | None = None, autoreset: bool = True,
                    **overrides: Any) -> BipedVectorEnv:
    """``num_envs`` bipeds on ``terrain``: the registered ids' vector entry point, so that
    ``gym.make_vec("plaid/Biped-gaps-v0", num_envs=64)`` steps them all in one
    ``mujoco.batch`` (not Gymnasium's ``SyncVectorEnv`` of single envs).

    ``config`` (default :class:`EnvConfig`'s) with ``terrain`` and ``overrides`` of its
    fields; ``max_episode_steps`` (the spec's, 100 s) sets ``episode_seconds`` from its
    ``control_hz``; ``num_threads``, ``seed`` and ``autoreset`` are
    :class:`BipedVectorEnv`'s."""
    config = dataclasses.replace(config or EnvConfig(), terrain=terrain, **overrides)
    if max_episode_steps is not None:
        if isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps, int) \
                or max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be an int >= 1, got {max_episode_steps!r}")
        config = dataclasses.replace(config, episode_seconds=max_episode_steps / config.control_hz)
    return BipedVectorEnv(num_envs, config, num_threads=num_threads, seed=seed,
                          autoreset=autoreset)
