"""Loading networks and policies from runs and checkpoints (``plaid.train.loading``)."""

from __future__ import annotations

from plaid.train import loading, runner


def test_the_runner_still_exports_the_loading_functions():
    # README and docs import them from the runner
    for name in ("load_networks", "load_policy_module", "load_policy"):
        assert getattr(runner, name) is getattr(loading, name)
