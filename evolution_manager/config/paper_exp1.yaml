# Experiment 1 of the paper (section 5): population 150, 450 generations,
# 10,000-step episodes, 2 foot-flag inputs, 11 target-angle outputs, the
# paper's fitness and its three early-termination rules (plus fall detection),
# random initial topologies grouped into species by K-means.
seed: 1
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
