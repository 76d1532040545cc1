# The sim settings walker.json was evolved with (its metadata.sim_settings):
#   ros2 run biped_sim sim --ros-args --params-file walker.params.yaml
# Written by `python -m evolution_manager.deploy --write-params --genome walker.json`; do not edit.
/**:
  ros__parameters:
    sim:
      physics_hz: 960
      control_hz: 60
      solver_iterations: 20
      ground_friction: 0.8
      self_collision: true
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
