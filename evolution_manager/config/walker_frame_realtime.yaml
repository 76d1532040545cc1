# Experiment 3 in the stance/swing frame, stage 4 (realtime): from a stage-3 population
# (gaits that last the full episode in four worlds), score in a fifth world where 3 % of
# the steps, drawn from the run's seed, act on the previous step's targets.  That is the
# realtime mode (`ros2 launch biped_sim walk.launch.py mode:=realtime`, `deploy
# --realtime`) as measured: its answers are late at 0.6 % of the steps on a busy 2-core
# machine, and the shipped stage-3 walker, which lasts the whole episode in lockstep,
# falls after 120 s there.  The constant step of latency of `walker_frame_walk` is
# harsher than the realtime mode and bred nothing in 5 generations; this is the
# realtime mode's own disturbance, with a margin of 5 (at 2 % the shipped walker lasts
# the episode with seed 2 by luck; at 3 % it falls after 4,116 steps).
#   evolve --config walker_frame_realtime --seed 2 \
#       --init-from results/probes/walker_frame_long_seed2/checkpoints/gen-0003.json \
#       --backend inprocess                                                    # stage 4
extends: walker_frame_long
worlds:
  names: [default, physics_2x, friction_low, friction_high, late_targets]
  late_target_share: 0.03
