seed: 1
sim:
  physics_hz: 960
  control_hz: 60
  solver_iterations: 20
  ground_friction: 0.8
  self_collision: true
  model_file: null
  stature: null
  body_mass: null
  muscle_model: hill
  muscle_strength_scale: 1.0
  contact_sensing: control_step
  foot_sensing: load
  foot_load_threshold: 0.05
  action_delay_steps: 0
  late_target_share: 0.0
  late_target_seed: 0
  engine:
    max_joint_velocity: 1000.0
    linear_damping: 0.0
    angular_damping: 0.0
    joint_damping: 0.0
    link_friction: 1.0
    rolling_friction: 0.0
    spinning_friction: 0.0
    restitution: 0.0
    contact_stiffness: null
    contact_damping: null
    contact_erp: 0.08
    friction_erp: 0.2
    joint_erp: 0.2
    global_cfm: 0.0
    split_impulse: true
    split_impulse_penetration_threshold: -0.04
    contact_breaking_threshold: 0.02
    contact_slop: 1.0e-05
    restitution_velocity_threshold: 0.2
    warm_starting_factor: 0.1
    solver_residual_threshold: 1.0e-07
    cone_friction: true
    non_contact_inner_iterations: 1
episode:
  max_steps: 10000
  fitness_eps: 1.0e-06
  both_feet_off:
    enabled: true
    grace_steps: 3
  feet_behind:
    enabled: true
    warmup_steps: 60
  target_out_of_limits:
    enabled: true
  fall:
    enabled: true
    bodies:
    - torso
    - head
    - left_upper_arm
    - left_forearm
    - right_upper_arm
    - right_forearm
    - left_thigh
    - left_shank
    - right_thigh
    - right_shank
  stalled:
    enabled: true
    window_steps: 600
    min_progress: 1.0
  min_step_length: 0.1
  start_velocity_noise: 0.0
  start_noise_seed: 0
inputs:
  extra: []
brain:
  output_map: limits
  output_margin: 0.05
  frame: stance_swing
  min_swing_steps: 6
fitness:
  mode: gait
  step_bonus: 0.1
  nominal_step_length: 0.5
  unstepped_weight: 0.2
  survival_bonus: 1.0
  speed_cap: 1.3
  energy_weight: 0.0
  flight_weight: 8.0
  penetration_weight: 20.0
  chatter_weight: 2.0
  behaviour_seconds: 30
neat:
  population_size: 150
  initial_population: random
  initial_connection_prob: 0.5
  initial_hidden_max: 3
  initial_extra_connections_max: 3
  initial_speciation: kmeans
  kmeans_species: 10
  kmeans_iterations: 50
  weight_init_stdev: 0.3
  weight_max: 8.0
  weight_mutation_rate: 0.8
  weight_perturb_prob: 0.9
  weight_perturb_power: 0.2
  weight_replace_stdev: 1.0
  add_node_rate: 0.03
  add_connection_rate: 0.05
  allow_recurrent: true
  recurrent_link_share: null
  add_connection_attempts: 20
  toggle_enable_rate: 0.0
  crossover_rate: 0.75
  mate_only_prob: 0.2
  crossover_average_prob: 0.0
  disabled_gene_inheritance: 0.75
  interspecies_mating_rate: 0.001
  compatibility_excess_coefficient: 1.0
  compatibility_disjoint_coefficient: 1.0
  compatibility_weight_coefficient: 0.4
  compatibility_threshold: 3.0
  normalize_min_genes: null
  dynamic_threshold: true
  target_species: 10
  threshold_control: proportional
  threshold_step: 0.3
  threshold_gain: 0.3
  threshold_min: 0.3
  threshold_max: null
  survival_threshold: 0.2
  elitism_min_species_size: 5
  stagnation_generations: 15
  population_stall_generations: 20
  stall_keep_species: 2
  restart_generations: null
  restart_stall_generations: null
  activation_slope: 4.9
  fitness_threshold: null
  invalid_fitness: 0.0
  selection: fitness
  novelty_neighbours: 15
  novelty_weight: 0.5
  novelty_archive_threshold: 1.0
  novelty_archive_raise_above: 4
  novelty_archive_patience: 10
worlds:
  names:
  - default
  - physics_2x
  - friction_low
  - friction_high
  - late_targets
  combine: worst
  push_velocity: 0.1
  late_target_share: 0.03
  draws: per_generation
run:
  generations: 30
  backend: inprocess
  address: ''
  workers: 1
  checkpoint_every: 1
  output_dir: runs
  name: walker_realtime_pg_seed1
  render: true
  render_max_steps: 1200
  fitness_threshold: null
  init_from: results/probes/walker_frame_gait_seed1/checkpoints/gen-0005.json
graph:
  namespace_prefix: w
  telemetry_every: 0
  executor: events
  startup_timeout_s: 60.0
  request_timeout_s: 10.0
  episode_timeout_s: 0.0
  max_attempts: 5
  secret_file: ''
