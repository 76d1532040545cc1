# Experiment 3 with the paper's two inputs only (the foot flags), stage 1 of 2:
# the walker preset's levers less the torso-pitch inputs, plus the stalled rule.
# Stage 2 is walker_flags_long (see README, "Experiment 3").
extends: walker
seed: 3
episode:
  stalled:                   # standing still ends it early (saves CPU, teaches nothing)
    enabled: true
    window_steps: 600        # 10 s
    min_progress: 1.0        # m of centre-of-mass progress per 10 s (0.1 m/s)
inputs:
  extra: []                  # the paper's two foot flags, nothing else
