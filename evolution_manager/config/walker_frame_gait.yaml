# Experiment 3 in the stance/swing frame, stage 4 (a walk the report passes): the three
# criteria the stage-3 gaits fail, scored together over the full episode in stage 3's
# four worlds.  The score is multiplied by
#   max(0, 1 - 8 x flight share)              a walk, not a jog (the goal: under 2 %)
#   max(0, 1 - 20 x deep-contact share)       soft landings (the report: under 1 %)
#   max(0, 1 - 2 x joint power above 30 Hz)   no chatter (the report: under 10 %)
# so a gait at each limit keeps 84 %, 80 % and 80 % of its score.  Seed 1's soft stage
# cured its walk's hard landings but bred a jog (flight 8.6 %: 31 % kept here); seed 3's
# stage 3 bred a walk (flight 0.1 %) whose joint power is 10.6 % chatter.  No latency
# world: seed 2's stage 4 (`walker_frame_walk`) made no progress in five generations
# because that world, which every stage-3 gait fails within 26 s, was the worst world
# of every genome (the realtime mode is checked apart, with `deploy --realtime`).
#   evolve --config walker_frame_gait --seed 1 \
#       --init-from results/probes/walker_frame_soft_seed1/checkpoints/gen-0003.json \
#       --backend inprocess                                                    # stage 4
extends: walker_frame_soft
fitness:
  flight_weight: 8.0         # score x max(0, 1 - 8 x share of control steps with both flags -1)
  chatter_weight: 2.0        # score x max(0, 1 - 2 x share of joint-power variance > 30 Hz)
