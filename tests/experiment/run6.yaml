# The plaid preset of 2026-12-17 (`git show 128719a:docs/RESULTS.md`, run 6), as written then
tasks: [flat, incline, steps, slopes, gaps]
blind_tasks: [flat]
methods: [plaid]
seeds: [0]
first: {steps: 409600}
transfer: {steps: 1000000}
multitask: {steps: 1000000}
distill: {steps: 300000}
stages:
  rl_flat: {eval_episodes: 0, stop_success: 0}
  tl_incline:
    total_steps: 2000000
    env.stall_seconds: 2.0
    env.curriculum.enabled: true
    env.reward.train_weights: {velocity: 0.4, pose: 0.25}
    eval_episodes: 0
    stop_success: 0
  tl_steps: {total_steps: 1638400}
  tl_slopes:
    total_steps: 819200
    eval_every: 204800
  tl_gaps:
    total_steps: 2457600
    init_min_std: 0.33
    env.reward.train_weights: {velocity: 0.4, pose: 0.25}
  distill_incline: {eval_episodes: 0, stop_success: 0}
  distill_steps: {eval_episodes: 0, stop_success: 0}
  distill_slopes: {eval_episodes: 0, stop_success: 0}
  distill_gaps:
    eval_episodes: 0
    stop_success: 0
    distill.epochs: 10
    task_weights: {gaps: 2}
    total_steps: 600000
train:
  num_envs: 64
  ppo: {update_dtype: auto}
  stop_success: 0.9
  env:
    train_terrains:
      incline: {ramp_length: [6, 10]}
    ground: heightfield
  eval_every: 409600
  eval_episodes: 5
  distill: {anneal_updates: 15, update_dtype: auto}
evaluation: {episodes: 10, final_episodes: 30, seconds: 100.0, seed: 2000, intermediate: experts}
