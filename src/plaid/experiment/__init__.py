"""Experiments: curricula of stages (PLAiD and its baselines), the grid that runs them, and the report."""
