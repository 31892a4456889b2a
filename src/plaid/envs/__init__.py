"""Environments: the vectorised biped env and single envs registered with Gymnasium."""

from plaid.envs.single import BipedEnv
from plaid.envs.vector import BipedVectorEnv, EnvConfig

__all__ = ["BipedEnv", "BipedVectorEnv", "EnvConfig", "register_envs"]


def register_envs() -> None:
    """Register ``plaid/Biped-<terrain>-v0`` for each of the paper's terrains."""
    import gymnasium as gym

    from plaid.physics.terrain import PAPER_TERRAINS

    for terrain in PAPER_TERRAINS:
        env_id = f"plaid/Biped-{terrain}-v0"
        if env_id not in gym.registry:
            gym.register(env_id, entry_point="plaid.envs.single:BipedEnv",
                         kwargs={"terrain": terrain}, max_episode_steps=None)


register_envs()
