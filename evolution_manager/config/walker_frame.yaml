# Experiment 3 with the paper's two foot flags only, seen in the stance/swing frame
# (brain.frame: neat_brain.controller): the network drives "the stance leg" and "the
# swing leg" instead of left and right, and the roles swap when the swing foot lands
# after at least min_swing_steps off the ground.  Alternation is then what one
# network does twice, not two halves that must learn to take turns.  The rest is
# walker_flags (the walker preset's levers less the torso inputs, the stalled rule).
#   evolve --config walker_frame --backend inprocess
extends: walker_flags
episode:
  max_steps: 1200            # 20 s while evolving
brain:
  frame: stance_swing
  min_swing_steps: 6         # 100 ms: shorter dips are heel-strike flicker
run:
  generations: 300
