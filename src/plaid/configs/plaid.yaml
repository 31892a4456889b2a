# The main job (`make run` = `plaid run`): the PLAiD curriculum over the paper's five terrains,
# sized for a 2-core laptop (under an hour). Budgets are env steps, so a run gives the same
# result on any machine; docs/RESULTS.md has what each stage took on the project's 2-core
# machine. One update is 64 envs x 128 steps = 8,192 env steps.
tasks: [flat, incline, steps, slopes, gaps]
blind_tasks: [flat, incline]
methods: [plaid]
seeds: [0]
first: {steps: 800000}        # flat from scratch (it walks after about 200k)
transfer: {steps: 1000000}    # each new skill by transfer learning ...
multitask: {steps: 1000000}
distill: {steps: 300000}      # ... then every skill so far distilled into one policy
stages:                       # some skills get other budgets
  tl_incline: {total_steps: 800000}
  tl_steps: {total_steps: 2000000}
  tl_gaps: {total_steps: 1500000}
train:
  num_envs: 64
  eval_every: 409600
  eval_episodes: 5
  distill: {anneal_updates: 15}
evaluation: {episodes: 10, seconds: 100.0, seed: 2000}
