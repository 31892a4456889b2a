tasks:
- flat
- incline
- steps
- slopes
- gaps
blind_tasks:
- flat
methods:
- plaid
- multitasker
- parallel
- tl-only
- tl-only-distill
seeds:
- 0
- 1
- 2
- 3
- 4
first:
  steps: 409600
  minutes: 0.0
transfer:
  steps: 1000000
  minutes: 0.0
multitask:
  steps: 1000000
  minutes: 0.0
distill:
  steps: 300000
  minutes: 0.0
train:
  task: flat
  algo: ppo
  seed: 0
  num_envs: 64
  total_steps: 2000000
  minutes: 0.0
  env:
    terrain: flat
    terrain_params: {}
    grid:
      dx: 0.025
      behind: 5.0
      length: 160.0
      flat_start: 2.0
      z_min: -40.0
      z_max: 110.0
    ground: boxes
    ground_boxes: 72
    control_hz: 30.0
    substeps: 12
    episode_seconds: 15.0
    random_start_phase: true
    action_mode: residual
    residual_scale: 0.5
    reward:
      weights:
        pose: 0.45
        joint_velocity: 0.05
        velocity: 0.2
        end_effector: 0.15
        root_height: 0.1
        torque: 0.05
      scales:
        pose: 2.0
        joint_velocity: 0.01
        velocity: 2.0
        end_effector: 20.0
        root_height: 40.0
        torque: 2.0
      target_speed: 1.0
    gait:
      speed: 1.0
      period: 1.1
      duty: 0.6
      clearance: 0.08
      hip_bob: 0.035
      reach: 0.985
      thigh: 0.43
      shin: 0.43
      ankle_height: 0.07
      lean: 0.0
      shoulder_swing: 0.25
      elbow:
      - 0.35
      - 0.1
      harmonics: 24
    max_joint_speed: 200.0
    training:
      stall_seconds: 0.0
      stall_distance: 0.5
      sink_depth: 0.0
      curriculum:
        enabled: false
        start: 0.0
        step: 0.1
        up_fraction: 0.5
        down_fraction: 0.25
      terrains:
        incline:
          ramp_length:
          - 6
          - 10
      speed_gate: 0.0
      reward_weights: null
      foothold: 0.0
  net:
    kind: blind
    hidden:
    - 512
    - 256
    activation: relu
    conv_filters: 8
    conv_width: 3
    terrain_dense: 32
    init_log_std: -1.0
    learn_std: true
  ppo:
    num_steps: 128
    epochs: 3
    minibatch_size: 2048
    gamma: 0.95
    lam: 0.95
    clip: 0.2
    lr: 0.0003
    lr_schedule: fixed
    desired_kl: 0.01
    max_kl: 0.05
    max_grad_norm: 1.0
    value_clip: 0.0
    entropy_coef: 0.0
    normalize_advantages: true
    policy_average: 0.0
    update_dtype: float32
  ptd:
    optimizer: sgd
    momentum: 0.9
    actor_lr: 0.001
    critic_lr: 0.001
    batch_size: 32
    replay_size: 20000
    gamma: 0.95
    epsilon_start: 0.2
    epsilon_end: 0.1
    epsilon_anneal_steps: 100000
    noise_std: 0.2
    steps_per_update: 16
    grad_steps_per_update: 16
    warmup_steps: 2048
    max_grad_norm: 1.0
    update_threads: 1
    actor_average: 0.999
  eval_every: 409600
  eval_episodes: 5
  eval_seconds: 100.0
  eval_seed: 1000
  eval_terrains: fresh
  success_fraction: 0.8
  checkpoint_every: 100000
  checkpoint_seconds: 60.0
  stop_success: 0.9
  stop_patience: 2
  stop_rule: streak
  torch_threads: 2
  physics_threads: 0
  init: ''
  init_min_std: 0.0
  clip_init_steps: 0
  clip_init_epochs: 10
  tasks: []
  task_weights: {}
  routed_tasks: []
  experts: {}
  distill:
    num_steps: 128
    epochs: 5
    minibatch_size: 512
    lr: 0.0003
    beta_start: 1.0
    beta_end: 0.0
    anneal_updates: 15
    noise_start: 0.2
    noise_end: 0.0
    loss: mse
    value_coef: 1.0
    dataset_size: 200000
    max_grad_norm: 1.0
    update_dtype: float32
    lr_decay_updates: 0
stages:
  rl_flat:
    eval_episodes: 0
    stop_success: 0
  tl_incline:
    total_steps: 2000000
    env.training:
      stall_seconds: 2.0
      curriculum:
        enabled: true
      reward_weights:
        velocity: 0.4
        pose: 0.25
    success_fraction: 0.6
    eval_every: 204800
  tl_steps:
    total_steps: 1638400
    eval_every: 204800
  tl_slopes:
    total_steps: 819200
    eval_every: 204800
  tl_gaps:
    total_steps: 3276800
    init_min_std: 0.33
    ppo.policy_average: 0.95
    env.training:
      reward_weights:
        velocity: 0.4
        pose: 0.25
      foothold: 0.25
  distill_incline:
    eval_episodes: 0
    stop_success: 0
  distill_steps:
    eval_episodes: 0
    stop_success: 0
  distill_slopes:
    eval_episodes: 0
    stop_success: 0
  distill_gaps:
    eval_episodes: 0
    stop_success: 0
    distill.epochs: 10
    task_weights:
      gaps: 2
    total_steps: 600000
    distill.value_coef: 0
    routed_tasks:
    - mixed
    env.training:
      terrains:
        incline:
          ramp_length:
          - 6
          - 10
        mixed:
          terrains:
          - incline
          - gaps
  multi_incline:
    total_steps: 2300000
    env.training:
      stall_seconds: 2.0
      curriculum:
        enabled: true
      reward_weights:
        velocity: 0.4
        pose: 0.25
    success_fraction: 0.6
    eval_every: 204800
  multi_steps:
    total_steps: 1938400
    eval_every: 204800
  multi_slopes:
    total_steps: 1119200
    eval_every: 204800
  multi_gaps:
    total_steps: 3876800
    init_min_std: 0.33
    ppo.policy_average: 0.95
    env.training:
      reward_weights:
        velocity: 0.4
        pose: 0.25
      foothold: 0.25
  rl_incline:
    total_steps: 2000000
    env.training:
      stall_seconds: 2.0
      curriculum:
        enabled: true
      reward_weights:
        velocity: 0.4
        pose: 0.25
    success_fraction: 0.6
    eval_every: 204800
  rl_steps:
    total_steps: 1638400
    eval_every: 204800
  rl_slopes:
    total_steps: 819200
    eval_every: 204800
  rl_gaps:
    total_steps: 3276800
    ppo.policy_average: 0.95
    env.training:
      reward_weights:
        velocity: 0.4
        pose: 0.25
      foothold: 0.25
  distill_all:
    eval_episodes: 0
    stop_success: 0
    distill.epochs: 10
    task_weights:
      gaps: 2
    total_steps: 600000
    distill.value_coef: 0
    routed_tasks:
    - mixed
    env.training:
      terrains:
        incline:
          ramp_length:
          - 6
          - 10
        mixed:
          terrains:
          - incline
          - gaps
evaluation:
  episodes: 20
  final_episodes: 30
  success_fraction: 0.8
  seconds: 100.0
  seed: 2000
  checkpoint: best
  intermediate: all
  score_at: stage
workers: 1
cluster:
  cpus_per_stage: 2
  retries: 2
