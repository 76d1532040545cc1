# Experiment 2 of the paper (section 5.2): population 466, 100 generations,
# otherwise experiment 1's set-up (paper_exp1.yaml): 10,000-step episodes, 2
# foot-flag inputs, 11 target-angle outputs, the paper's fitness and its three
# early-termination rules (plus fall detection), random initial topologies
# grouped into species by K-means, and the same measured choices (contact
# sensing, output margin) for what the paper leaves open.
extends: paper_exp1
neat:
  population_size: 466
  kmeans_species: 15
  target_species: 15
run:
  generations: 100
