# The paper's system, not plaid's modernised one: the PLAiD curriculum over the five terrains
# with the paper's learner (positive-TD / CACLA, `algo: ptd`, for every RL stage), absolute PD
# targets (the paper's actions: each joint's range middle + half range x action, not the
# clip's pose + a residual) and the released code's reward (times plaid's speed gate while
# training, below), sized for a 2-core machine:
#   plaid run --preset paper                  # into out/paper
#   plaid experiment paper --out out/paper    # the same chain; --methods for the baselines
# Everything else is the `plaid` preset's (networks, 64 envs, 15 s training episodes,
# evaluations, the distillations) but for the paper's blind incline and the rules left out
# (below), so a difference from `plaid run` is the learner's, the action mode's, the reward's
# or those.
#
# Budgets. One PTD update is 16 steps x 64 envs = 1,024 env steps with 16 gradient steps of 32
# samples: 128 small gradient steps (4,096 samples) per 8,192 env steps, where PPO's update
# passed 5 epochs over all 8,192 (its default then; about a quarter of its time). So PTD
# steps the env about 1.2x as fast as PPO: measured 4.7k and 5.3k train env steps/s on flat
# (blind net, quiet machine, 2026-12-16, runs of docs/BENCHMARKS.md's "positive-TD" section)
# against PPO's 4k; the sighted stages on terrain go about 25 % slower (as the main job's
# PPO stages do), about 3.6k/s with their evaluations and scoring. Estimate: rl_flat 2.05M steps
# about 8 minutes, each transfer stage 1.64M about 8 minutes (32 for the four), the four
# distillations with their scoring and the final 30-episode scoring about 14 (as in the main
# job): about 55 minutes in all; measured 48.6 (rl_flat 7.9, transfer stages 6.3-7.7, the
# distillations 2.1-3.5 each; docs/RESULTS.md, "The paper's system"). Absolute actions learn more slowly per sample than residual
# ones (PPO had not walked in 549k steps with them, docs/DECISIONS.md), hence flat's 2.05M.
#
# No terrain curriculum and no stall termination, for tl_incline or anywhere: the paper had
# neither (the `plaid` preset needs both to get the biped up the 20-25 degree incline: without
# them its PPO experts stood at the foot of the slope, so this one may well too). No stopping
# rule either: every stage trains to its budget, as in the paper. And the paper's inclines:
# the `plaid` preset's training inclines end (`env.training.terrains`), these do not.
tasks: [flat, incline, steps, slopes, gaps]
blind_tasks: [flat, incline]  # the paper's: blind nets for flat and incline (section 8.1),
                              # terrain inputs injected at the first distillation
methods: [plaid]
seeds: [0]
first: {steps: 2048000}       # flat from scratch: 2,000 PTD updates
transfer: {steps: 1638400}    # each new skill by transfer learning: 1,600 updates
multitask: {steps: 1638400}   # (MultiTasker stages, with --methods multitasker)
distill: {steps: 300000}      # the `plaid` preset's distillations
train:
  algo: ptd                   # every RL stage; the distillations are DAgger (algo distill)
  num_envs: 64
  eval_every: 409600          # 400 PTD updates
  eval_episodes: 5
  distill: {anneal_updates: 15, update_dtype: float32}  # as the plaid preset's, every CPU
  # The PTD settings are PTDConfig's defaults: the released code's batch (32), replay (20,000),
  # gamma (0.95) and critic rate (1e-3); the paper's SGD with momentum 0.9 and epsilon-greedy
  # exploration (0.2 -> 0.1 over 100,000 gradient steps); plaid's actor rate 1e-3, gradient
  # clip 1.0 and averaged actor (0.999), without which the policy did not keep walking.
  env:
    # The trainer's 15 s training episodes (TrainConfig.env's, which a `train.env` mapping
    # starts from; the released code capped them at 256 actions, 8.5 s; evaluations are 100 s
    # either way).
    episode_seconds: 15.0
    action_mode: absolute
    # The released code's reward (TerrainRLSim's cScenarioExpImitate::CalcReward, DeepMimic-
    # style, each term in [0, 1]):
    #   0.5 exp(-2 e_pose) + 0.05 exp(-0.005 e_vel) + 0.15 exp(-40 e_end_effector)
    #   + 0.1 exp(-10 e_root_height) + 0.2 exp(-1 |dv_com|^2)
    # with no torque term. Same weights and scales here; plaid's errors (plaid.task.reward)
    # differ from the code's as follows:
    # - pose, joint_velocity: both weight each joint's squared error by its DiffWeight (ankles
    #   0.2, the rest 0.3), but the code divides the weights by their sum over the root and the
    #   11 joints (root 1: 4.1 in all) and adds the root's rotation (angular velocity) error;
    #   plaid uses the raw weights (3.1 over the 11 joints) and no root term. For the same joint
    #   errors plaid's e_pose and e_vel are 4.1x the code's, so these two terms are stricter
    #   here (the code's terms exactly would be scales 2 / 4.1 = 0.49 and 0.005 / 4.1 = 0.0012).
    # - end_effector: the code averages over its two end effectors (the ankles) the squared
    #   error of (forward position relative to the centre of mass, height above the ground);
    #   plaid sums over four (feet and forearms) the squared error of (x, z) relative to the
    #   root, so its error is larger and counts the hands.
    # - velocity (the code's centre-of-mass term): the code's dv_com is the full 2-D (forward
    #   and vertical) difference from the clip's own centre-of-mass velocity at that instant
    #   (0.1 |dv|^2 at scale 10); plaid's error is (forward centre-of-mass velocity - 1 m/s)^2,
    #   against a constant target.
    # - root_height: the same in both (root height above the ground under the root against
    #   the clip's).
    # - torque: not in the code (the paper's text has an L2 torque penalty): weight 0, and its
    #   scale unused. Both give 0 reward on a fall, which ends the episode.
    #
    # One departure: the speed gate (plaid's; not in the paper or its code). Training rewards
    # are multiplied by 1 - 0.5 + 0.5 min(v / 1 m/s, 1), v the forward centre-of-mass speed.
    # Without it positive-TD kept its balance and lost its pace (slow walks of 70-82 m in
    # 100 s, success 0, in a 15-minute run on flat); with it, with residual actions, every
    # evaluation after the first walk crossed all 10 terrains, and with absolute actions
    # success held 0.8-1.0 for 11 minutes, about 3 times as long as without it, before falls
    # came back (docs/DECISIONS.md, "Positive-TD that keeps walking"). Evaluations and the
    # scores drop the gate (EnvConfig.for_evaluation): the score is the released reward's.
    reward:
      weights: {pose: 0.5, joint_velocity: 0.05, velocity: 0.2, end_effector: 0.15,
                root_height: 0.1, torque: 0.0}
      scales: {pose: 2.0, joint_velocity: 0.005, velocity: 1.0, end_effector: 40.0,
               root_height: 10.0}
    training: {speed_gate: 0.5}
stages:
  rl_flat:                    # the one fresh policy starts at the clip: its mean fitted to the
    clip_init_steps: 32768    # clip's PD targets (MSE 0.25 -> 0.0002); so fitted, absolute
                              # actions walked flat in 1.9 minutes (docs/DECISIONS.md)
  # the `plaid` preset's distillations: scored right after they end, not evaluated meanwhile
  # (plaid's last one passes 10 epochs over each rollout, measured after this preset's run)
  distill_incline: {eval_episodes: 0}
  distill_steps: {eval_episodes: 0}
  distill_slopes: {eval_episodes: 0}
  distill_gaps: {eval_episodes: 0}
evaluation: {episodes: 20, final_episodes: 30, seconds: 100.0, seed: 2000, intermediate: experts,
             score_at: end}     # as the main job's: every stage scored in one pass at the end
