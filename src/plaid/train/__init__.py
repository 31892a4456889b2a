"""Training: the trainer (``plaid.train.runner.Trainer``), its config, state, stopping rules,
evaluation, checkpoints and logs."""
