"""Environments: the vectorised biped env and single envs registered with Gymnasium."""

from plaid.envs.config import EnvConfig
from plaid.envs.single import BipedEnv
from plaid.envs.vector import BipedVectorEnv, make_vector_env

__all__ = ["BipedEnv", "BipedVectorEnv", "EnvConfig", "make_vector_env", "register_envs"]


def register_envs() -> None:
    """Register ``plaid/Biped-<terrain>-v0`` for each of the paper's terrains, with the paper's
    100 s episodes as ``max_episode_steps`` (Gymnasium's TimeLimit truncates them),
    ``plaid.viz.env.make_biped_env`` as the entry point (a :class:`BipedEnv` with the side view
    as its renderer, loaded by ``gym.make``) and :func:`plaid.envs.vector.make_vector_env` as
    the vector entry point (``gym.make_vec``)."""
    import gymnasium as gym

    from plaid.envs.single import MAX_EPISODE_STEPS
    from plaid.physics.terrain import PAPER_TERRAINS

    for terrain in PAPER_TERRAINS:
        env_id = f"plaid/Biped-{terrain}-v0"
        if env_id not in gym.registry:
            gym.register(env_id, entry_point="plaid.viz.env:make_biped_env",
                         vector_entry_point="plaid.envs.vector:make_vector_env",
                         kwargs={"terrain": terrain}, max_episode_steps=MAX_EPISODE_STEPS)


register_envs()
