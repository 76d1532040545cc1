# Experiment 3 in the stance/swing frame, stage 4 (soft landings): from a stage-3
# population (gaits that last the full episode in four worlds), multiply the score by
# (1 - 20 x the share of the substeps on the ground that sink more than 5 mm into it),
# the validity report's penetration limit.  Seed 1's stage 3 bred a walk (duty factor
# 0.60, flight 2.1 %) that lasts the episode in all four worlds and through the graph in
# realtime mode, but lands so hard (37 body weights) that 3.9 % of its ground substeps
# at 960 Hz sink deeper than 5 mm, and the report fails it (p99 5.8 mm; at 1920 Hz it
# has none: the sinking is the solver's, not the gait's).  A gait at the report's limit
# (1 %) keeps 80 % of its score, that walk 22 %, one with 5 % nothing.
#   evolve --config walker_frame_soft --seed 1 \
#       --init-from results/probes/walker_frame_long_seed1/checkpoints/gen-0006.json \
#       --backend inprocess                                                    # stage 4
extends: walker_frame_long
fitness:
  penetration_weight: 20.0   # score x max(0, 1 - 20 x share of ground substeps > 5 mm deep)
