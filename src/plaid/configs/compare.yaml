# PLAiD against its baselines at one budget: every method over flat, incline and steps, with
# smaller stages than the main job so that two seeds of all five methods fit in under an hour
# on 2 cores (stages shared between methods run once):
#   plaid experiment compare --methods plaid,multitasker,parallel,tl-only,tl-only-distill \
#       --seeds 0-1 --out out/compare
tasks: [flat, incline, steps]
blind_tasks: [flat, incline]
methods: [plaid, multitasker, parallel, tl-only, tl-only-distill]
seeds: [0, 1]
first: {steps: 409600}
transfer: {steps: 499712}
multitask: {steps: 499712}
distill: {steps: 163840}
train:
  eval_every: 163840
  eval_episodes: 5
  distill: {anneal_updates: 12}
evaluation: {episodes: 6, seconds: 100.0, seed: 2000}
