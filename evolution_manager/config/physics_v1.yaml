# Physics v1: the simulator as every committed champion up to December 2026 was evolved
# in, each Bullet setting that shapes the motion stated instead of left to the engine's
# defaults (pybullet 3.2.7): 240 Hz, the paper's PID torque, Bullet's velocity clamp and
# link damping, touch-sensing feet.  A preset says `extends: physics_v1`, `validate
# --physics physics_v1` measures a genome under it, and every committed result's
# config states these values explicitly, so they replay bit for bit whatever
# SimConfig's defaults are (the default physics is v2: docs/physics.md, "Convergence
# study").  What each setting does: docs/physics.md, "Engine settings".
# sim.contact_sensing (when a touch is read) and the body (model, stature, mass) are
# left to the run config: v1 runs used both contact_sensing values.
sim:
  physics_hz: 240               # 4.17 ms substeps
  control_hz: 60                # 4 substeps per control step
  solver_iterations: 20         # numSolverIterations (PyBullet's own default: 50)
  ground_friction: 0.8          # times engine.link_friction = the contact's friction
  self_collision: true
  muscle_model: pid_v1          # the PID torque with a symmetric strength clamp
  foot_sensing: contact         # a foot flag is +1 for any contact point, loaded or not
  foot_load_threshold: 0.05     # (unused with foot_sensing contact)
  muscle_strength_scale: 1.0
  engine:
    max_joint_velocity: 100.0   # btMultiBody::m_maxCoordinateVelocity, rad/s (m/s root slides)
    linear_damping: 0.03999999910593033    # btMultiBody default 0.04f (single precision)
    angular_damping: 0.03999999910593033   # btMultiBody default 0.04f (single precision)
    joint_damping: 0.0          # URDF <dynamics damping>, none
    link_friction: 1.0          # lateral friction of every body (URDF default: 0.5)
    rolling_friction: 0.0
    spinning_friction: 0.0
    restitution: 0.0
    contact_stiffness: null     # rigid contacts, penetration corrected by contact_erp
    contact_damping: null
    contact_erp: 0.08           # PyBullet's m_erp2
    friction_erp: 0.2
    joint_erp: 0.2              # m_erp: joint limits
    global_cfm: 0.0
    split_impulse: true
    split_impulse_penetration_threshold: -0.04
    contact_breaking_threshold: 0.02
    contact_slop: 0.00001
    restitution_velocity_threshold: 0.2
    warm_starting_factor: 0.1
    solver_residual_threshold: 1.0e-07
    cone_friction: true
    non_contact_inner_iterations: 1
