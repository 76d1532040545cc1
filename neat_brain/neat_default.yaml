# NeatConfig: every NEAT parameter with its default (neat_brain/config.py).
# Defaults are Stanley & Miikkulainen (2002), section 4.1, where the paper gives a value
# ('NEAT: ...' in the comment); otherwise the comment says where the value comes from.
# An unknown key or an impossible value (negative size, probability outside [0, 1])
# is refused at load with a ConfigError naming the file and the key.
# The XOR benchmark's settings on top of these: benchmarks/xor.py (XOR_CONFIG), docs/neat.md.

# ---- Population and initial population
# genomes per generation (NEAT: 150)
population_size: 150
# 'minimal': inputs+bias fully connected to outputs, no hidden nodes (NEAT); 'random': random topologies (the biped paper's start)
initial_population: minimal
# 'random' start: chance of each input/bias->output link (at least one link is always made)
initial_connection_prob: 0.5
# 'random' start: each genome gets 0..this many hidden nodes, each made by splitting a link
initial_hidden_max: 3
# 'random' start: each genome gets 0..this many extra random links
initial_extra_connections_max: 3
# every output also starts with a link to itself (a drawn weight): a memory of its own last value from generation 0; needs allow_recurrent (not NEAT's start: docs/neat.md, the DPNV study)
initial_output_self_loops: false
# how generation 0 is grouped: compatibility threshold (NEAT) or K-means on innovation-aligned gene vectors (the biped paper)
initial_speciation: compatibility
# K for the K-means start; 0 means target_species
kmeans_species: 0
# Lloyd iterations of the K-means start
kmeans_iterations: 50

# ---- Connection weights
# new weights ~ N(0, this)
weight_init_stdev: 1.0
# weights are clamped to [-weight_max, weight_max]
weight_max: 8.0
# chance a genome's weights are mutated (NEAT: 0.8)
weight_mutation_rate: 0.8
# per weight: perturbed with this chance, else replaced (NEAT: 0.9)
weight_perturb_prob: 0.9
# perturbation ~ N(0, this)
weight_perturb_power: 0.5
# replacement weight ~ N(0, this)
weight_replace_stdev: 1.0

# ---- Structural mutation
# add-node mutation chance (NEAT: 0.03)
add_node_rate: 0.03
# add-connection mutation chance (NEAT: 0.05; 0.3 for large pops)
add_connection_rate: 0.05
# add-connection may close cycles and self-loops (needed for the recurrent biped brain; false keeps nets feed-forward)
allow_recurrent: true
# null: add-connection tries any pair (recurrent or not, as allow_recurrent says); a share p (NEAT C++ recur_only_prob, 0.2 in its pole2 runs): with chance p it tries only recurrent links, half of its tries self-loops, else only feed-forward ones
recurrent_link_share: null
# candidate links tried before add-connection gives up
add_connection_attempts: 20
# chance to flip one connection's enabled flag (not in the paper; 0 keeps its behaviour)
toggle_enable_rate: 0.0

# ---- Mating
# share of offspring from crossover (NEAT: 25% from mutation only)
crossover_rate: 0.75
# chance a crossover child is not mutated (NEAT C++ mate_only_prob)
mate_only_prob: 0.2
# chance a crossover averages matching weights instead of picking one parent's (NEAT C++ mate_multipoint_avg_prob: 0.4; paper: 0)
crossover_average_prob: 0.0
# chance an inherited gene disabled in a parent is disabled (NEAT)
disabled_gene_inheritance: 0.75
# chance a crossover takes the mate from another species (NEAT)
interspecies_mating_rate: 0.001

# ---- Speciation (delta = c1 E/N + c2 D/N + c3 W)
# c1 (NEAT: 1.0)
compatibility_excess_coefficient: 1.0
# c2 (NEAT: 1.0)
compatibility_disjoint_coefficient: 1.0
# c3 (NEAT: 0.4)
compatibility_weight_coefficient: 0.4
# delta_t: same species below this distance (NEAT: 3.0)
compatibility_threshold: 3.0
# N (gene count normaliser) is 1 for genomes below this size and the larger gene count from it on; null: never normalise, N = 1 (NEAT C++)
normalize_min_genes: null
# steer the threshold each generation toward target_species
dynamic_threshold: true
# species count the dynamic threshold aims at
target_species: 10
# dynamic threshold rule: 'step': threshold_step toward target_species every generation; 'proportional': a relative change of threshold_gain times the relative species-count error (clipped to +-1)
threshold_control: proportional
# 'step' control: threshold change per generation
threshold_step: 0.3
# 'proportional' control: threshold *= 1 + gain * clip((species - target) / target, -1, 1)
threshold_gain: 0.3
# dynamic threshold never goes below this
threshold_min: 0.3
# dynamic threshold never goes above this (null: no cap)
threshold_max: null

# ---- Reproduction
# top fraction of each species allowed to reproduce (NEAT C++: 0.2)
survival_threshold: 0.2
# a species with MORE members than this keeps its champion unchanged
elitism_min_species_size: 5
# a species that has not improved in this many generations stops reproducing (NEAT: 15)
stagnation_generations: 15
# if the best fitness has not improved in this many generations, only the top stall_keep_species species reproduce (NEAT: 20)
population_stall_generations: 20
# species kept on a population stall
stall_keep_species: 2
# a run with a goal (fitness_threshold or an is_solution test) that has not met it this many generations after its start starts again from a fresh initial population (innovations, keys, generations and evaluations count on; a restart strategy as in Auger & Hansen 2005); null: never
restart_generations: null
# such a run also starts again when its attempt's best fitness has not improved in this many generations; null: never
restart_stall_generations: null
# a in f(x) = 1/(1+exp(-a x)) (NEAT: 4.9)
activation_slope: 4.9

# ---- Evaluation
# optional: Population.run stops once the best fitness reaches this
fitness_threshold: null
# fitness given to a genome whose fitness is NaN, inf or negative
invalid_fitness: 0.0

# ---- Selection (neat_brain/novelty.py)
# what reproduction ranks by: 'fitness' (NEAT); 'novelty' (novelty search, Lehman & Stanley 2011); 'blend': (1 - novelty_weight) * fitness + novelty_weight * novelty, each min-max scaled over the generation (Cuccu & Gomez 2011). Novelty needs the task's behaviours (neat_brain/novelty.py)
selection: fitness
# k: novelty = mean distance to the k nearest behaviours of the generation and the archive (Lehman & Stanley 2011: 15)
novelty_neighbours: 15
# 'blend': the novelty's share of the selection score
novelty_weight: 0.5
# rho_min at the start: a behaviour more novel than this joins the archive (it adapts: up 20 % after a generation adding more than novelty_archive_raise_above, down 5 % after novelty_archive_patience generations adding none)
novelty_archive_threshold: 1.0
# archive additions in one generation above which rho_min rises (Lehman & Stanley 2008: 4)
novelty_archive_raise_above: 4
# generations without an addition after which rho_min falls (Lehman & Stanley 2008: 2,500 evaluations, 10 generations of 250)
novelty_archive_patience: 10
