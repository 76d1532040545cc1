# Experiment 3 in the stance/swing frame, stage 4 (a walk, not a jog): the soft stage's
# penetration term and a flight term together, over the full episode in stage 3's four
# worlds.  Score x max(0, 1 - 8 x flight share) x max(0, 1 - 20 x deep-contact share).
# Seed 1's soft stage cured its walk's hard landings but bred a jog (flight 8.6 %, which
# keeps 31 % here); seed 2's stage 4 (`walker_frame_walk`, flight weight 4 plus a latency
# world) made no progress in five generations because the latency world, which every
# stage-3 gait fails within 26 s, was the worst world of every genome.  So no latency
# world here (the realtime mode is checked apart, with `deploy --realtime`), and a flight
# weight at which the goal's walk (under 2 % flight) keeps over 84 % and a 12.5 % jog
# nothing.
#   evolve --config walker_frame_gait --seed 1 \
#       --init-from results/probes/walker_frame_soft_seed1/checkpoints/gen-0003.json \
#       --backend inprocess                                                    # stage 4
extends: walker_frame_soft
fitness:
  flight_weight: 8.0         # score x max(0, 1 - 8 x share of control steps with both flags -1)
