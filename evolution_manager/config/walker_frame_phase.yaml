# Experiment 3 in the stance/swing frame with a phase clock, stage 1 (20 s episodes):
# the frame also gives the network stance_phase, a ramp from -1 at each landing to +1 one
# second later (brain.phase_steps, neat_brain.controller).  Why: between landings the two
# flags are constant, and the walkers bred without it hold their targets constant there
# (the best of them, results/walker_frame_gait, varies its 11 targets by a median of 0.00
# degrees within a single support after its first 3 steps), so its cadence is that of a
# passive fall onto the swing leg: 145 lead changes in 166.7 s, single supports of 0.69 s,
# while the muscles swing a hanging leg through 50 degrees in 0.23 s.  A clock lets the
# targets move through a stance (push off late, place the swing foot sooner).  It is a
# third network input, computed in the brain from the flags' history and its own step
# count, not a sensor; the sim still sends only the two foot flags.
#   evolve --config walker_frame_phase --seed 3 --backend inprocess       # stage 1
extends: walker_frame
brain:
  phase_steps: 60            # the ramp's length: 1 s at 60 Hz (a human step is 0.55 s)
