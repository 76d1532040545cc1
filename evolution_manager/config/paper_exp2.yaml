# Experiment 2 of the paper (section 5.2): population 466, 100 generations,
# 10,000-step episodes, 2 foot-flag inputs, 11 target-angle outputs, the
# paper's fitness and its three early-termination rules (plus fall detection),
# random initial topologies grouped into species by K-means.  One setting the
# paper leaves open is chosen by measurement (README, "Configuration"): a foot
# flag reports a touch during any of the control step's physics substeps.
seed: 1
sim:
  contact_sensing: control_step   # a foot bouncing off for one 4 ms substep still reads +1
episode:
  max_steps: 10000
neat:
  population_size: 466
  initial_population: random
  initial_speciation: kmeans
  kmeans_species: 15
  weight_init_stdev: 0.3
  dynamic_threshold: true
  target_species: 15
run:
  generations: 100
  checkpoint_every: 1
