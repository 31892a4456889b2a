"""The learners: PPO, the paper's positive-TD actor-critic (PTD, alias CACLA) and DAgger
distillation, with their configs and losses."""
