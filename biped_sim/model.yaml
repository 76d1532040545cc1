# The 2D sagittal skeleton: 12 boxes, 11 revolute "muscle" joints.
#
# Every figure is a fraction of stature or body mass, so one file serves any
# body size; SimConfig.stature / SimConfig.body_mass override the defaults.
#
# Sources
#   [W]  D. A. Winter, Biomechanics and Motor Control of Human Movement, 4th ed.
#        (Wiley 2009), Table 4.1: segment mass fractions and centre-of-mass
#        positions (after Dempster 1955); segment lengths as fractions of
#        stature after Drillis & Contini 1966 (Winter Fig. 4.1).
#   [A]  American Academy of Orthopaedic Surgeons sagittal range-of-motion
#        norms (measured values: Soucie et al. 2011, Haemophilia 17:500).
#   [T]  Peak joint moments of a 75 kg adult: maximal voluntary knee and hip
#        extension 200-300 N m, ankle plantarflexion 150-250, shoulder 60-100,
#        elbow 60-80, neck 20-40 (collected in shared/reference/physics-facts.md;
#        walking needs ankle 105-120, knee 40-65, hip 60-100).
#   Box depths/widths are not in [W]; they are rough body dimensions chosen
#   for collision and looks (they only change the inertia slightly).

format: biped-model
version: 1

stature: 1.75      # m, default body height (ANSUR 1988 male mean 1.756 m)
body_mass: 75.0    # kg

# Strength and gains below are for this reference body; the model scales
# torques by (mass * stature) and damping by (mass * stature^2) for other sizes.
reference:
  stature: 1.75
  body_mass: 75.0

# mass: fraction of body mass [W]; length: fraction of stature [W];
# com: centre of mass from the proximal joint as a fraction of the length [W];
# depth (x, sagittal) and width (y) of the box as fractions of stature.
segments:
  torso:      # greater trochanter to glenohumeral joint; COM at 0.50 [W]
    mass: 0.497
    length: 0.288
    com: 0.50
    depth: 0.11
    width: 0.17
  head:       # head + neck, shoulder to vertex (0.182 H); Winter puts the COM
    mass: 0.081   # at the ear canal, 0.936 H - 0.818 H = 0.118 H above the
    length: 0.182 # shoulder = 0.648 of this box's length
    com: 0.648
    depth: 0.11
    width: 0.09
  upper_arm:  # COM 0.436 from the shoulder [W]
    mass: 0.028
    length: 0.186
    com: 0.436
    depth: 0.05
    width: 0.05
  forearm:    # forearm + hand, 0.146 H + 0.108 H; COM 0.682 of the forearm
    mass: 0.022   # length (0.146 H) from the elbow = 0.392 of the box [W]
    length: 0.254
    com: 0.392
    depth: 0.04
    width: 0.04
  thigh:      # COM 0.433 from the hip [W]
    mass: 0.100
    length: 0.245
    com: 0.433
    depth: 0.08
    width: 0.08
  shank:      # knee to ankle; COM 0.433 from the knee [W]
    mass: 0.0465
    length: 0.246
    com: 0.433
    depth: 0.06
    width: 0.06
  foot:       # 0.152 H long, 0.039 H high (ankle height) [W]; COM mid-foot
    mass: 0.0145
    length: 0.152   # along x for the foot
    com: 0.50
    depth: 0.039    # the foot's height (z)
    width: 0.05

# The ankle sits on top of the foot this fraction of the foot length from
# the heel (the malleoli are about a quarter of the way along the foot).
ankle_from_heel: 0.25

# Sideways (y) offsets of the limb layers, fractions of stature: looks only,
# every joint axis is y so the offsets never leave the plane.
layout:
  arm_y: 0.115
  leg_y: 0.05

# Angles in degrees, positive = flexion (neck: forward, shoulder/hip: limb
# forward, elbow/knee: flexion, ankle: dorsiflexion).  Limits = AAOS norms [A]:
# neck 45 flex / 45 ext, shoulder 180 / 60, elbow 150 / 0, hip 120 / 30,
# knee 135 / 0, ankle 20 dorsiflexion / 50 plantarflexion.
# strength: torque limit of the muscle (N m) [T].
# kp (N m/rad), ki (N m/(rad s)), kd (N m s/rad): the PID of the muscle.  kd
# stays well below 2 I/dt of the light distal links (foot about the ankle:
# I ~ 0.014 kg m^2, 2 I/dt ~ 6.5 at 240 Hz), which is why the ankle damping is small.
# A large ankle ki (150) made the whole-body sway oscillate and grow; hip kd 60
# made it fall; these values stand still (measured, docs/physics.md).
joints:
  neck:
    lower: -45
    upper: 45
    strength: 30
    kp: 150
    ki: 30
    kd: 4
  shoulder:
    lower: -60
    upper: 180
    strength: 80
    kp: 100
    ki: 20
    kd: 3
  elbow:
    lower: 0
    upper: 150
    strength: 70
    kp: 60
    ki: 10
    kd: 1.5
  hip:
    lower: -30
    upper: 120
    strength: 250
    kp: 1000
    ki: 300
    kd: 30
  knee:
    lower: 0
    upper: 135
    strength: 250
    kp: 1000
    ki: 50
    kd: 15
  ankle:
    lower: -50
    upper: 20
    strength: 200
    kp: 800
    ki: 20
    kd: 4

# The integral term's torque is clamped to this fraction of the strength
# (anti-windup), and it only integrates while the muscle is not saturated.
integral_limit: 0.5

# Standing pose (degrees, positive = flexion) used at reset.
standing_pose:
  neck: 0
  shoulder: 0
  elbow: 0
  hip: 0
  knee: 0
  ankle: 0
