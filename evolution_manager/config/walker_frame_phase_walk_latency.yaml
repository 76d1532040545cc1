# Experiment 3 with the phase clock, stage 4: stage 3 (walker_frame_phase_walk) with the
# validity report's one-step-latency world scored too, the worst of six worlds counting.
# Why: stage 3's walks pass its draws of late targets (3 % of the steps, drawn anew each
# generation) and still fall where the targets arrive with real latency.  Seed 2's 3602
# fell after 198 steps in the realtime mode; in process, one late step at step 0 alone
# ends it after 199 steps, as do 11 of the 200 single late steps among its first 200
# (runs of 600 steps), while seed 3's 4208 and 4579 survive all 200.  A draw of 3 % meets
# its first 110 steps about three times, so an elite passes most draws by luck.  The
# latency world delays every target by one control step, from the standing pose at step
# 0 on: a walk that lasts it has no fatal late step.  It costs a sixth episode a genome.
#   evolve --config walker_frame_phase_walk_latency --seed 2 \
#       --init-from <walker_frame_phase_walk run> --backend inprocess          # stage 4
extends: walker_frame_phase_walk
worlds:
  names: [default, physics_2x, friction_low, friction_high, late_targets, latency]
