# `make evolve`: a real evolution through the node graph that finishes in a few
# minutes on 2 cores.  Paper-faithful rules and inputs (2 foot flags, 11 target
# angles, fitness max(max(L_x, R_x), eps), random initial topologies grouped by
# K-means); smaller population, fewer generations and 20 s episodes.
# Paper-scale runs: --config paper_exp1 / paper_exp2.
seed: 1
episode:
  max_steps: 1200          # 20 s at 60 Hz (the paper: 10,000 = 166.7 s)
neat:
  population_size: 120
  initial_population: random
  initial_speciation: kmeans
  kmeans_species: 6
  weight_init_stdev: 0.3   # start inside the joint limits more often (see README)
  dynamic_threshold: true
  target_species: 6
run:
  generations: 40
