# Experiment 3 with the paper's two inputs only, stage 2: walker_long without the
# torso-pitch inputs, started from a walker_flags population:
#   evolve --config walker_flags --seed 3 --backend inprocess      # stage 1, 40 s episodes
#   evolve --config walker_flags_long --init-from runs/walker_flags-seed3 --seed 3 --backend inprocess
# Stage 1 breeds runners (distance pays however fast it comes); here distance counts
# at most 1 m/s times the time survived, so the only way up is to last longer.
seed: 3
episode:
  max_steps: 10000           # the paper's full episode, 166.7 s
  both_feet_off:
    grace_steps: 3           # 50 ms: contact flickers at heel strike (longer lets it hop)
  feet_behind:
    warmup_steps: 60         # 1 s to get going
  stalled:                   # standing still ends it: a stander costs 166.7 s of physics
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
  speed_cap: 1.0             # m/s: faster than a brisk walk earns nothing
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
  generations: 100
