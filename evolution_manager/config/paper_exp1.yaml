# Experiment 1 of the paper (section 5): population 150, 450 generations,
# 10,000-step episodes, 2 foot-flag inputs, 11 target-angle outputs, the
# paper's fitness and its three early-termination rules (plus fall detection),
# random initial topologies grouped into species by K-means.  Two settings the
# paper leaves open are chosen by measurement (README, "Configuration"): a foot
# flag reports a touch during any of the control step's physics substeps, and
# the outputs' angle range reaches 2 % of each joint's range past its limits.
seed: 1
sim:
  contact_sensing: control_step   # a foot bouncing off for one 4 ms substep still reads +1
brain:
  output_margin: 0.02    # rule 3 fires past |net input| 0.80, not 0.62 (default 0.05)
episode:
  max_steps: 10000
neat:
  population_size: 150
  initial_population: random
  initial_speciation: kmeans
  kmeans_species: 10
  weight_init_stdev: 0.3
  dynamic_threshold: true
  target_species: 10
run:
  generations: 450
  checkpoint_every: 1
