"""Experiment presets: YAML files of ExperimentConfig fields (``plaid experiment NAME``)."""
