# Experiment 3 in the stance/swing frame, stage 3: walker_frame_worlds (four worlds,
# the worst counts) over the paper's full 10,000-step episode, with walker_long's speed
# cap raised to a human's preferred walking speed, from a stage-2 population.  Stage
# 2's 20 s episodes cannot tell a gait that lasts 30 s from one that lasts the whole
# 166.7 s (its first champion, replayed unclipped, ended in a flight after 66 s); here
# the only way up is to last longer, in every world.
#   evolve --config walker_frame_long --seed 2 --init-from runs/walker_frame_worlds-seed2 \
#       --backend inprocess                                                          # stage 3
extends: walker_frame_worlds
episode:
  max_steps: 10000           # the paper's full episode, 166.7 s
fitness:
  speed_cap: 1.3             # m/s: distance counts at most this times the time survived;
                             # a human's preferred walking speed, above the goal's 1.0 m/s
run:
  generations: 100
