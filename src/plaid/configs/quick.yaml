# A first look in about 6 minutes: the whole PLAiD curriculum over the five terrains with small
# budgets and short evaluations (average score 0.54 on the 2-core machine); use the
# `plaid` preset for results.
#   plaid run --preset quick
tasks: [flat, incline, steps, slopes, gaps]
first: {steps: 307200}
transfer: {steps: 65536}
multitask: {steps: 65536}
distill: {steps: 32768}
train:
  eval_every: 0
  eval_episodes: 4
  eval_seconds: 20.0
  distill: {anneal_updates: 3}
evaluation: {episodes: 4, final_episodes: 8, seconds: 20.0}
