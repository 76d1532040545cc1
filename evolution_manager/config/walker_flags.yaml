# Experiment 3 with the paper's two inputs only (the foot flags), stage 1 of 2:
# the walker preset's levers less the torso-pitch inputs, plus the stalled rule.
# Stage 2 is walker_flags_long (see README, "Experiment 3").
seed: 3
episode:
  max_steps: 2400            # 40 s while evolving (the goal is 10,000; see README)
  both_feet_off:
    grace_steps: 3           # 50 ms: contact flickers at heel strike (longer lets it hop)
  feet_behind:
    warmup_steps: 60         # 1 s to get going
  stalled:                   # standing still ends it early (saves CPU, teaches nothing)
    enabled: true
    window_steps: 600        # 10 s
    min_progress: 1.0        # m of centre-of-mass progress per 10 s (0.1 m/s)
  fall:                      # only the feet may touch the ground: no knee-walking or crawling
    bodies: [torso, head, left_upper_arm, left_forearm, right_upper_arm, right_forearm,
             left_thigh, left_shank, right_thigh, right_shank]
inputs:
  extra: []                  # the paper's two foot flags, nothing else
fitness:
  mode: gait                 # stepped COM distance + alternating steps + survival
brain:
  output_map: limits         # targets inside the joint limits: rule 3 never fires
neat:
  population_size: 150
  initial_population: random
  initial_speciation: kmeans
  kmeans_species: 10
  weight_init_stdev: 0.3
  weight_perturb_power: 0.2
  dynamic_threshold: true
  target_species: 10
run:
  generations: 300
