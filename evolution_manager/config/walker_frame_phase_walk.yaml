# Experiment 3 with the phase clock, stage 3 (a walk, not a jog): stage 2's score with
# the flight term scoring what the walk goal measures and nearly twice as steep:
#   max(0, 1 - 15 x share of physics substeps with the ground carrying <= 5 % of the weight)
# Why the measure: stage 2 counts control steps with both flags -1, and a flag averages a
# foot's load over its control step, so a bounce inside one reads as support: over the
# whole episode the shipped 3814 is 1.73 % in flight by the flags and 3.64 % in the
# validity report, whose share the goal (under 2 %) is.  Why 15: with stage 2's 8 the
# fastest gaits win although they jog (3814, 0.98 m/s, beat seed 1's 4396, 0.70 m/s with
# 1.73 %); at 15 a walk at the goal (1.0 m/s, 250 steps, 2 %) keeps 70 % and outscores
# both by 60 % or more, and only a weight above about 45 would rank the slow walk first.
#   evolve --config walker_frame_phase_walk --seed 1 \
#       --init-from results/probes/walker_frame_phase_gait_seed1/checkpoints/gen-0003.json \
#       --backend inprocess                                                    # stage 3
extends: walker_frame_phase_gait
fitness:
  flight_weight: 15.0        # score x max(0, 1 - 15 x flight share)
  flight_measure: load       # the report's flight share (substeps), not the flags'
