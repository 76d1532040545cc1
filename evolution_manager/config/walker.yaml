# Experiment 3 (beyond the paper): aim for a walker that survives the whole episode
# with alternating steps.  Each lever is a documented switch; everything else is
# the paper's set-up (see README, "Experiment 3").
seed: 1
episode:
  max_steps: 2400            # 40 s while evolving (the goal is 10,000; see README)
  both_feet_off:
    grace_steps: 3           # 50 ms: contact flickers at heel strike (longer lets it hop)
  feet_behind:
    warmup_steps: 60         # 1 s to get going
  fall:                      # only the feet may touch the ground: no knee-walking or crawling
    bodies: [torso, head, left_upper_arm, left_forearm, right_upper_arm, right_forearm,
             left_thigh, left_shank, right_thigh, right_shank]
inputs:
  extra: [torso_pitch, torso_pitch_velocity]   # balance needs to feel the tilt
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
