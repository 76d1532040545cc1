# Experiment 3 in the stance/swing frame, stage 4: from a stage-3 population (gaits that
# last the full episode in four worlds but jog: 10.75 % of the time in flight, duty
# factor 0.48, and one control step of target latency ends them after 26 s), score in a
# fifth world, a constant step of target latency, and multiply the score by
# (1 - 4 x flight share), so a gait with 10 % flight keeps 60 % and a walk (under 2 %)
# keeps over 92 %.  Still the full episode: a 40 s version of this stage bred in three
# generations a gait that lasts 40 s in all five worlds but only 40-69 s of the 166.7 s
# (it forgets what stage 3 selected for), so the episode stays whole.
#   evolve --config walker_frame_walk --seed 2 --init-from runs/walker_frame_long-seed2 \
#       --backend inprocess                                                          # stage 4
extends: walker_frame_long
worlds:
  names: [default, physics_2x, friction_low, friction_high, latency]
fitness:
  flight_weight: 4.0         # score x max(0, 1 - 4 x share of control steps with both flags -1)
