# Experiment 3 with the phase clock, stage 2: everything the walk goal and the realtime
# mode ask, scored at once over the full 10,000-step episode.  Stage 5's score (the
# preset walker_frame_gait_realtime: flight, hard landings and chatter terms, the worst
# of the worlds 960 Hz, 1920 Hz, friction 10 % lower and higher and late targets drawn
# anew each generation, speed cap 1.3 m/s) on stage 1's clocked networks.  Why no
# stages between: stage 1's walkers already keep their gait over the full episode
# (seed 3's genome 1488 after 11 generations of 20 s episodes: 151.7 m in 9,933 steps,
# 0.92 m/s, flight 2.2 %, physically valid), unlike the unclocked lineage, which needed
# the worlds and the full episode one stage at a time.
#   evolve --config walker_frame_phase_gait --seed 3 \
#       --init-from <walker_frame_phase run> --backend inprocess               # stage 2
extends: walker_frame_gait_realtime
brain:
  phase_steps: 60            # as stage 1 (walker_frame_phase): the population's shape
