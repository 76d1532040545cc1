# Experiment 3 in the stance/swing frame, stage 2 of 2: walker_frame with every genome
# scored in the worlds the validity report replays (twice the physics rate, ground
# friction 10 % lower and 10 % higher) beside the default one, keeping the worst score,
# so a gait that exists in one world only (walker_frame seed 2's first 20 s champion
# fell at 1920 Hz and with 10 % more friction) earns nothing.  Four worlds cost four
# times the physics of stage 1.
#   evolve --config walker_frame --seed 2 --backend inprocess                       # stage 1
#   evolve --config walker_frame_worlds --seed 2 --init-from runs/walker_frame-seed2 \
#       --backend inprocess                                                          # stage 2
extends: walker_frame
worlds:
  names: [default, physics_2x, friction_low, friction_high]
  combine: worst
