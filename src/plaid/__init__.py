"""plaid: learn locomotion skills one at a time and merge them into one controller (PLAiD).

Importing plaid registers the Gymnasium envs ``plaid/Biped-<terrain>-v0``.
"""

__version__ = "0.1.0"

from plaid import envs as _envs  # noqa: E402,F401  (registers the Gymnasium ids)
