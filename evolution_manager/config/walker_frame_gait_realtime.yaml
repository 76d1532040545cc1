# Experiment 3 in the stance/swing frame, stage 5 (a walk the report passes, in realtime):
# stage 4's score (flight, hard landings and chatter) in stage 4's four worlds plus
# `late_targets`, where 3 % of the steps (drawn at random) act on the previous
# step's targets, as the realtime mode does when an answer is late; the worst world counts.
# Seed 1's stage 4 bred a walk the report passes (genome 12224) that falls after 72.6 s
# in the realtime mode with only 2 late steps: robustness to late answers is what it lacks
# for `deploy --realtime`, and `walker_frame_realtime` showed on seed 2 that this world,
# unlike a constant step of latency, can be climbed (48 to 70 in 3 generations).
#   evolve --config walker_frame_gait_realtime --seed 1 \
#       --init-from results/probes/walker_frame_gait_seed1/checkpoints/gen-0005.json \
#       --backend inprocess                                                    # stage 5
# Draws per generation (2026-12-24): with the run's one draw of late steps (`draws:
# fixed`, seed 1's first 3 generations of this stage, results/probes/
# walker_frame_gait_realtime_seed1) the best score rose by learning that draw, and the
# genome that did it lasted the episode under none of four others; a new draw each
# generation is what the realtime mode does.
extends: walker_frame_gait
worlds:
  names: [default, physics_2x, friction_low, friction_high, late_targets]
  late_target_share: 0.03
  draws: per_generation
