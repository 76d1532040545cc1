# Experiment 3, stage 2 (a curriculum step): the walker preset's levers, full
# 10,000-step episodes and a speed cap, started from a stage-1 population:
#   evolve --config walker --seed 3 --backend inprocess            # stage 1, 40 s episodes
#   evolve --config walker_long --init-from runs/walker-seed3 --seed 3 --backend inprocess
# Stage 1 breeds runners (distance pays however fast it comes); here distance counts
# at most 1 m/s times the time survived, so the only way up is to last longer.
extends: walker
seed: 3
episode:
  max_steps: 10000           # the paper's full episode, 166.7 s
  stalled:                   # standing still ends it: a stander costs 166.7 s of physics
    enabled: true
    window_steps: 600        # 10 s
    min_progress: 1.0        # m of centre-of-mass progress per 10 s (0.1 m/s)
fitness:
  speed_cap: 1.0             # m/s: faster than a brisk walk earns nothing
run:
  generations: 100
