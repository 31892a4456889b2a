"""plaid: learn locomotion skills one at a time and merge them into one controller (PLAiD).

Importing plaid registers the Gymnasium envs ``plaid/Biped-<terrain>-v0`` (``gym.make`` and
``gym.make_vec``). ``plaid.Policy.load(run)`` loads a trained policy (:mod:`plaid.policy`).
"""

__version__ = "0.1.0"

from plaid import envs as _envs  # noqa: E402,F401  (registers the Gymnasium ids)

__all__ = ["Policy", "__version__"]


def __getattr__(name: str):
    if name == "Policy":  # imported on first use: torch loads only for those who ask
        from plaid.policy import Policy

        return Policy
    raise AttributeError(f"module 'plaid' has no attribute {name!r}")
