# PLAiD against its baselines at one budget: every method over flat, slopes and steps, with
# smaller stages than the main job so that two seeds of all five methods fit in about an hour
# on 2 cores (stages shared between methods run once):
#   plaid experiment compare-small --seeds 0-1 --out out/compare-small
# Slopes, not the paper's incline: at these budgets every method's incline expert stood at the
# foot of the slope (2026-12-14), while slopes is crossed within 410k steps, so the comparison
# is between policies that keep or lose a skill they have (docs/RESULTS.md).
tasks: [flat, slopes, steps]
blind_tasks: [flat]
methods: [plaid, multitasker, parallel, tl-only, tl-only-distill]
seeds: [0, 1]
first: {steps: 307200}        # 37.5 updates of 64 envs x 128 steps
transfer: {steps: 409600}
multitask: {steps: 409600}
distill: {steps: 122880}
train:
  eval_every: 204800
  eval_episodes: 5
  distill: {anneal_updates: 8}
evaluation: {episodes: 5, final_episodes: 10, seconds: 100.0, seed: 2000}
