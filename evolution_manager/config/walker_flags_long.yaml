# Experiment 3 with the paper's two inputs only, stage 2: walker_long without the
# torso-pitch inputs, started from a walker_flags population:
#   evolve --config walker_flags --seed 3 --backend inprocess      # stage 1, 40 s episodes
#   evolve --config walker_flags_long --init-from runs/walker_flags-seed3 --seed 3 --backend inprocess
# Stage 1 breeds runners (distance pays however fast it comes); here distance counts
# at most 1 m/s times the time survived, so the only way up is to last longer.
extends: walker_long
inputs:
  extra: []                  # the paper's two foot flags, nothing else
