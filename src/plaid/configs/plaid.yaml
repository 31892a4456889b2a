# The main job (`make run` = `plaid run`): the PLAiD curriculum over the paper's five terrains,
# sized for a 2-core laptop (about an hour). Budgets are env steps, so a run gives the same
# result on any machine; the minutes are what they took on the project's 2-core machine
# (docs/RESULTS.md).
tasks: [flat, incline, steps, slopes, gaps]
blind_tasks: [flat, incline]
methods: [plaid]
seeds: [0]
first: {steps: 1000000}
transfer: {steps: 1200000}
multitask: {steps: 1200000}
distill: {steps: 600000}
train:
  num_envs: 64
  eval_every: 300000
  eval_episodes: 5
  distill: {anneal_updates: 20}
evaluation: {episodes: 10, seconds: 100.0, seed: 2000}
