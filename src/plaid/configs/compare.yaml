# PLAiD against its baselines at one budget: every method over flat, incline and steps, with
# smaller stages than the main job so that two seeds of all five methods fit in about 45 minutes
# on 2 cores (stages shared between methods run once):
#   plaid experiment compare --seeds 0-1 --out out/compare
# Every RL stage that learns the incline uses the terrain curriculum and the stall termination
# (as the main job's tl_incline); docs/RESULTS.md's comparison predates them (issue 9 reruns it).
tasks: [flat, incline, steps]
blind_tasks: [flat, incline]
methods: [plaid, multitasker, parallel, tl-only, tl-only-distill]
seeds: [0, 1]
first: {steps: 307200}        # 37.5 updates of 64 envs x 128 steps
transfer: {steps: 409600}
multitask: {steps: 409600}
distill: {steps: 122880}
stages:       # every RL stage that learns the incline: the curriculum and the stall rule
  tl_incline: &incline_rules {env.stall_seconds: 2.0, env.curriculum.enabled: true}
  rl_incline: *incline_rules
  multi_incline: *incline_rules
  multi_steps: *incline_rules
train:
  eval_every: 204800
  eval_episodes: 5
  distill: {anneal_updates: 8}
evaluation: {episodes: 5, final_episodes: 10, seconds: 100.0, seed: 2000}
