# Experiment 3 with the phase clock, stage 3b (speed at low flight): stage 3
# (walker_frame_phase_walk) with a flight term that lets 1.5 % pass and is twice as
# steep above it:
#   max(0, 1 - 30 x max(0, share of substeps with the ground carrying <= 5 % - 0.015))
# Why: stage 3 charges every bit of flight, so its walks traded speed for flight they
# did not need to lose.  Three seeds reached valid walks under the goal's 2 % (seed 2's
# 3602 at 0.33 %, seed 3's 4208 at 1.63 %), all at 0.70-0.79 m/s against the goal's 1.0:
# at 15 per unit, 3602's kind keeps 95 % and a 1.0 m/s walk at 1.5 % keeps 78 %.  With the
# allowance every gait under 1.5 % keeps it all and competes on distance and steps; a
# walk at 2 % keeps 85 %, one at 3 % 55 % and the 3.64 % of stage 2's 3814 (a jog's bounce)
# 36 %, so the goal's 2 % stays the wall it is.
#   evolve --config walker_frame_phase_speed --seed 2 \
#       --init-from <walker_frame_phase_walk run>/checkpoints/gen-NNNN.json \
#       --backend inprocess                                                    # stage 3b
extends: walker_frame_phase_walk
fitness:
  flight_weight: 30.0        # score x max(0, 1 - 30 x max(0, flight share - 1.5 %))
  flight_allowance: 0.015
