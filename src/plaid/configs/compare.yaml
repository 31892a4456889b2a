# The paper's experiment (its Tables 1 and 2, Figures 2, 3, 5 and 8): PLAiD against
# MultiTasker, Parallel, TL-Only and TL-Only with Distill over the five terrains, seeds 0-4:
#   plaid experiment compare --out out/compare --reuse out/plaid   # PLAiD's stages from a
#                                                    # five-seed run of the plaid preset
# Every kind of stage has the main job's recipe (preset `plaid`, below to the line), applied
# alike to every method that has it: PLAiD's stages are the main job's, with the same keys,
# and TL-Only's tl_<task> take tl_<task>'s settings. Where a method needs its own choice
# (docs/DECISIONS.md, "The paper's experiment, fairly"):
# - equal env steps per new skill: a MultiTasker stage gets the budget of PLAiD's transfer
#   stage and distillation for that skill, and the same skill's shaping;
# - Parallel learns each skill from scratch with the transfer stage's settings and budget;
# - Parallel's and TL-Only's one distillation of every expert (distill_all) is PLAiD's last.
tasks: [flat, incline, steps, slopes, gaps]
blind_tasks: [flat]           # the paper learns incline blind too; ours sees (docs/DECISIONS.md)
methods: [plaid, multitasker, parallel, tl-only, tl-only-distill]
seeds: [0, 1, 2, 3, 4]
first: {steps: 409600}        # flat from scratch (it crosses flat ground after about 200k)
transfer: {steps: 1000000}    # each new skill by transfer learning ...
multitask: {steps: 1000000}
distill: {steps: 300000}      # ... then every skill so far distilled into one policy
stages:                       # some skills get other budgets; a transfer stage ends sooner when
  rl_flat: {eval_episodes: 0, stop_success: 0}  # its budget is one evaluation: scoring is it
  tl_incline:                 # it has learned (stop_success below)
    total_steps: 2000000      # 20-25 degrees: only a terrain curriculum gets the biped up it
    env.training:             # and it may not stand still on the way: 0.5 m every 2 s
      stall_seconds: 2.0
      curriculum: {enabled: true}
      reward_weights: {velocity: 0.4, pose: 0.25}  # speed paid twice the paper's in
                              # training (scored on the paper's): 70.3 m per 100 s, not 61.3
    success_fraction: 0.6     # learned = 60 m per 100 s without a fall, the incline's bar (the
    eval_every: 204800        # 80 m of a crossing came only at 2M): on boxes it stopped at
                              # 1.23M, an expert of 71.9 m on the 30 scoring terrains, in 6.8
                              # minutes against 13.2 (DECISIONS.md, "The incline learned at")
  tl_steps:                   # the slopes student crossed steps at the first evaluation of
    total_steps: 1638400      # 409,600 on both seeds of run 7: evaluated twice as often, two
    eval_every: 204800        # can end it there
  tl_slopes:                  # the steps student already crosses slopes: two evaluations of a
    total_steps: 819200       # quarter of the budget each can end it at 409,600
    eval_every: 204800
  tl_gaps:                    # 400 updates at most (learned at 3.28M on boxes, seed 0: at 300
    total_steps: 3276800      # it was a 0.70 expert), exploring as a flat expert does: the
    init_min_std: 0.33        # distilled student's std (0.14) made a 0.78 gaps expert, 0.33 a
                              # 0.92 one (60 episodes, docs/DECISIONS.md, "Gaps");
    ppo.policy_average: 0.95  # the expert it keeps is the average of its last ~20 updates,
                              # not the last one (DECISIONS.md, "The gaps expert's settings,
                              # and an averaged PPO policy")
    env.training:
      reward_weights: {velocity: 0.4, pose: 0.25}  # trained, as the incline, on speed over
                              # the clip's pose (one seed, an anecdote: DECISIONS.md, "Gaps")
      foothold: 0.25          # and a heel or toe at the ground's level over a gap costs a
                              # quarter of the step's reward, in training only: on seeds 0-2
                              # the final policy crossed 1.00, 1.00, 0.97 of the gaps against
                              # 0.83, 0.97, 0.90 (DECISIONS.md, "Feet clear of a gap's edges")
  # a distillation's policy is scored (at the end, with every stage): an evaluation while it
  # trains would choose nothing
  distill_incline: {eval_episodes: 0, stop_success: 0}
  distill_steps: {eval_episodes: 0, stop_success: 0}
  distill_slopes: {eval_episodes: 0, stop_success: 0}
  distill_gaps:               # the final policy: 10 epochs over each rollout, not 5 (3 seeds of
    eval_episodes: 0          # it from the same experts: incline 60.0-60.5 m against 57.8-61.1,
    stop_success: 0           # mixed falls 13-20 % against 13-30 %, gaps alike; 1.3x its
    distill.epochs: 10        # training time: docs/DECISIONS.md, "The main job in 30 minutes")
    task_weights: {gaps: 2}   # gaps on 21 of the 64 envs, 10-11 on each other task: on three
                              # seeds gaps 0.84 against 0.76, mixed 0.94 against 0.84
    total_steps: 600000       # and twice the others' steps: on three seeds gaps 0.90 against
                              # 0.84 at 300k, the rest alike; 4.5 minutes more on an AVX2 CPU
                              # (DECISIONS.md, "The last distillation keeps gaps ...")
    distill.value_coef: 0     # and it keeps its start's critic, which nothing learns from: the
                              # same policy to the last bit, in 0.6x the update's time
                              # (DECISIONS.md, "The last distillation keeps its start's critic")
    routed_tasks: [mixed]     # and 9 envs on incline and gaps pieces, each state labelled by
    env.training:             # the expert of the piece under the biped: where a gap comes
      terrains:               # into view near an incline's top
        incline: {ramp_length: [6, 10]}
        mixed: {terrains: [incline, gaps]}
  # --- the baselines' stages: the same recipe per skill ------------------------------------
  multi_incline:              # MultiTasker: flat and incline on 32 envs each, tl_incline's
    total_steps: 2300000      # shaping, its budget and distill_incline's (2.0M + 0.3M)
    env.training:
      stall_seconds: 2.0
      curriculum: {enabled: true}
      reward_weights: {velocity: 0.4, pose: 0.25}
    success_fraction: 0.6
    eval_every: 204800
  multi_steps: {total_steps: 1938400, eval_every: 204800}  # 1,638,400 + 300,000
  multi_slopes: {total_steps: 1119200, eval_every: 204800}  # 819,200 + 300,000
  multi_gaps:                 # 3,276,800 + 600,000, with tl_gaps' settings
    total_steps: 3876800
    init_min_std: 0.33
    ppo.policy_average: 0.95
    env.training:
      reward_weights: {velocity: 0.4, pose: 0.25}
      foothold: 0.25
  rl_incline:                 # Parallel: each skill from scratch, the transfer stage's recipe
    total_steps: 2000000
    env.training:
      stall_seconds: 2.0
      curriculum: {enabled: true}
      reward_weights: {velocity: 0.4, pose: 0.25}
    success_fraction: 0.6
    eval_every: 204800
  rl_steps: {total_steps: 1638400, eval_every: 204800}
  rl_slopes: {total_steps: 819200, eval_every: 204800}
  rl_gaps:
    total_steps: 3276800
    ppo.policy_average: 0.95
    env.training:
      reward_weights: {velocity: 0.4, pose: 0.25}
      foothold: 0.25
  distill_all:                # Parallel's and TL-Only with Distill's one distillation: PLAiD's
    eval_episodes: 0          # last (distill_gaps)
    stop_success: 0
    distill.epochs: 10
    task_weights: {gaps: 2}
    total_steps: 600000
    distill.value_coef: 0
    routed_tasks: [mixed]
    env.training:
      terrains:
        incline: {ramp_length: [6, 10]}
        mixed: {terrains: [incline, gaps]}
train:
  num_envs: 64
  ppo: {update_dtype: float32}  # on every CPU, not bfloat16 where it is native: with it one
                              # seed's gaps fell to 0.87 (DECISIONS.md, "One update dtype ...")
  stop_success: 0.9           # learned: two training evaluations in a row cross 0.9 of theirs,
                              # each on its own terrains (eval_terrains: fresh, the default);
                              # not `stop_rule: pooled`, which stopped seed 1's gaps expert at
                              # 0.8 (DECISIONS.md, "A stop rule that pools ...")
  env:                        # training inclines end (6-10 m, then 2-5 m level), as mixed
    training:                 # terrain's do; scoring keeps the paper's (DECISIONS.md,
      terrains:               # "Inclines that end")
        incline: {ramp_length: [6, 10]}
    ground: boxes             # 1.2x the env's speed of the height field, and the same skills
                              # (DECISIONS.md, "The ground as boxes")
    substeps: 12              # 2.78 ms physics steps, not 16 of 2.08: 29.0 minutes against 37.6
                              # on one day, every success as high or higher, the paper's score
                              # about 0.01 lower (DECISIONS.md, "Physics timestep")
  eval_every: 409600
  eval_episodes: 5
  distill: {anneal_updates: 15, update_dtype: float32}
# every stage's policy scored on every task and mixed (20 episodes; the final policies 30): the
# whole task x stage matrix and the paper's Figure 5 (TL-Only after each stage), on the main
# job's terrains and episode counts, so PLAiD's experts and final policies score as in the plaid
# preset (its reused stages are scored on the cells it did not score). Each stage is scored as
# it ends, so a partial grid reports what has finished.
evaluation: {episodes: 20, final_episodes: 30, seconds: 100.0, seed: 2000, intermediate: all,
             score_at: stage}
