# The main job (`make run` = `plaid run`): the PLAiD curriculum over the paper's five terrains,
# sized for a 2-core laptop (25.8 minutes on a CPU with AVX2 only, run 22; 33.3 and 37.0 for
# the same numbers on days 1.16x and 1.28x slower than run 17's, whose 30.7 still distilled
# distill_gaps' critic; 28 with AMX on run 3's height field and budgets). Budgets are env
# steps, fixed before the run, and every update is in float32 on every CPU, so a run computes
# the same kind of numbers on any machine (DECISIONS.md, "One update dtype on every CPU");
# docs/RESULTS.md has what each stage took. One update is 64 envs x 128 steps = 8,192 env steps.
tasks: [flat, incline, steps, slopes, gaps]
blind_tasks: [flat]           # the paper learns incline blind too; ours sees (docs/DECISIONS.md)
methods: [plaid]
seeds: [0]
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
# each expert scored on its own task (20 episodes), the final policy on all six and mixed (30):
# the cells of the forgetting table and the bars. Forgetting pairs the two on the expert's
# terrains: on 10, one fall of the final policy's moved gaps' score by -5.5 % (run 13), on 20
# by -2.8 %, under half a bar; 30 would cost evaluation and scoring 10.5 % of the job
# (docs/DECISIONS.md, "Experts scored on 20 terrains"). The distillations between are not
# scored (`intermediate: learned` scores them too, 0.8 minutes more): docs/DECISIONS.md, "The
# main job in 30 minutes". All six policies are scored after the last stage, in one pass of 280
# bipeds with every number the same: 1.10-1.21x faster than one pass per stage (docs/DECISIONS.md,
# "Every stage scored in one pass at the end")
evaluation: {episodes: 20, final_episodes: 30, seconds: 100.0, seed: 2000, intermediate: experts,
             score_at: end}
