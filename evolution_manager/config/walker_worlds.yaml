# Experiment 3 under physics v2, scored in two worlds at once (docs/physics.md,
# "Evolving over several worlds"): every genome runs at the default physics rate and
# at twice it, and keeps the worse score, so a gait that exists at one step size only
# (the first v2 probe's shuffle fell at step 106 at 1920 Hz) earns nothing.  Short
# 10 s episodes while evolving: the 2x world costs twice the physics.
#   evolve --config walker_worlds --backend inprocess
#   evolve --config walker_worlds --init-from results/probes/walker_v2 --backend inprocess
extends: walker
episode:
  max_steps: 600             # 10 s
worlds:
  names: [default, physics_2x]
  combine: worst
run:
  generations: 200
