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

# ------------------------------------------------------------------ hill muscles
# Parameters of SimConfig.muscle_model "hill" (docs/physics.md, "Muscle model"):
# the PID above stays the servo that turns the target into a command; a muscle
# per direction turns the command into torque.  Values for the reference body
# (1.75 m, 75 kg); peaks and passive torques scale with mass * stature like the
# strengths (Anderson 2007 normalise by the same product).
#
# Sources
#   [A07] D. E. Anderson, M. L. Madigan, M. A. Nussbaum, "Maximum voluntary
#         joint torque as a function of joint angle and angular velocity: model
#         development and application to the lower limb", J Biomech 40 (2007)
#         3105-3113, Table 3, men 18-25 y: peak = C1 * mass * height * g
#         (C1 hip ext 0.161, hip flex 0.113, knee ext 0.163, knee flex 0.087,
#         ankle plantarflexion 0.095, dorsiflexion 0.033; table as transcribed in
#         RBDL addons/muscle/Millard2016TorqueMuscle.cc, Anderson2007Table3Mean).
#   [M19] M. Millard, A. L. Emonds, M. Harant, K. Mombaur, "A reduced muscle model
#         and planar musculoskeletal model fit for the simulation of whole-body
#         movements", J Biomech 89 (2019) 11-20: joint torque generators fitted to
#         one male gymnast (RBDL Millard2016TorqueMuscle.cc, GymnastWholeBody):
#         max shortening speed (rad/s), torque at half that speed, and the
#         shoulder and elbow peaks (an athlete: likely above an untrained adult).
#   [T]   as above (shared/reference/physics-facts.md): neck 20-40 N m.
#   [S21] N. Sarabon, Z. Kozinc, M. Perman, Front Physiol 12 (2021) 767941: adult
#         men, mid-range knee extension 2.92-3.45 N m/kg, flexion 1.15-1.62 N m/kg
#         (a cross-check of [A07]: 219-259 and 86-122 N m at 75 kg).
#   [Th03] D. G. Thelen, J Biomech Eng 125 (2003) 70-77 (OpenSim Thelen2003Muscle
#         defaults): activation 15 ms, deactivation 50 ms.
#   [GH10] H. Geyer, H. Herr, IEEE TNSRE 18 (2010) 263-273: Hill curve, eccentric
#         force N = 1.5 (also Katz 1939: 1.5-1.8 x isometric in isolated muscle).
#   [F19] A. Falisse et al., J R Soc Interface 16 (2019) 20190402, passive joint
#         torques k1 exp(k2 (q - q_upper)) + k3 exp(k4 (q - q_lower)) (code:
#         3dpredictsim PassiveMoments/PassiveMomentsData.m, after Anderson 1999):
#         hip flexion limit 2.44 N m, 5.05/rad, extension limit 1.51, 21.88;
#         knee 11.03, 11.33 / 6.09, 33.94; ankle dorsiflexion 2.03, 38.11 /
#         plantarflexion 0.18, 12.12; trunk (lumbar) flexion 0.25, 20.36 /
#         extension 0.35, 30.72, at the angles (degrees, + = flexion here) hip
#         103.7 / -40.0, knee 137.5 / -7.4, ankle 29.8 / -42.4, trunk 30.0 / -9.7
#         (their theta_pass in radians: 1.81/-0.698, 2.4/-0.13, 0.52/-0.74,
#         0.5236/-0.17, signs turned to this model's).
#   Assumed (no joint-specific source at hand, marked "assumed"): the neck's
#   speeds and curvature (those of the arm joints); the passive curves of the
#   neck (the trunk's), shoulder (the hip's), both at this model's limits, and
#   the elbow (the knee's, shifted to the elbow's flexion limit).
hill:
  activation_time: 0.015     # s [Th03]
  deactivation_time: 0.050   # s [Th03]
  eccentric_plateau: 1.5     # [GH10]
  # Servo gains that differ from the PID's (joints above).  The activation lag (15 ms up,
  # 50 ms down) turns the PID's small ankle damping into negative damping of whole-body
  # sway: with ankle kd 4 quiet standing oscillates at 0.5 Hz, growing, and falls after
  # 11 s at 240 Hz (kd 6-8 at 480 Hz sway 2.5-3.3 deg).  kd 12 is about I/dt of the
  # unloaded foot about the ankle at 960 Hz (0.013 kg m^2 x 960 Hz = 12.5: deadbeat
  # explicit damping): at 960 Hz it stands 20 s with a sway of 0.29 deg (kd 4: 0.61) and
  # an open-loop motion agrees with 1920 Hz to 0.8 cm (kd 4: 2.6).  It needs physics_hz
  # >= 960 (at 480 Hz, 2 I/dt = 12.5: the edge of stability).  docs/physics.md,
  # "Servo gains" and "Convergence study".
  servo:
    ankle: {kd: 12}
  joints:
    neck:
      flexion: {peak: 20, max_speed: 18.0, half_speed_torque: 0.25}    # [T] low end; assumed
      extension: {peak: 40, max_speed: 18.0, half_speed_torque: 0.25}  # [T] high end; assumed
      passive: {flexion_angle: 45.0, flexion_torque: 0.25, flexion_stiffness: 20.36,
                extension_angle: -45.0, extension_torque: 0.35,
                extension_stiffness: 30.72}   # trunk [F19] at this model's limits, assumed
    shoulder:
      flexion: {peak: 91.1, max_speed: 19.08, half_speed_torque: 0.25}      # [M19]
      extension: {peak: 127.4, max_speed: 16.25, half_speed_torque: 0.25}   # [M19]
      passive: {flexion_angle: 180.0, flexion_torque: 2.44, flexion_stiffness: 5.05,
                extension_angle: -60.0, extension_torque: 1.51,
                extension_stiffness: 21.88}   # hip [F19] at this model's limits, assumed
    elbow:
      flexion: {peak: 101.4, max_speed: 18.1, half_speed_torque: 0.19}      # [M19]
      extension: {peak: 69.9, max_speed: 18.45, half_speed_torque: 0.19}    # [M19]
      passive: {flexion_angle: 152.5, flexion_torque: 11.03, flexion_stiffness: 11.33,
                extension_angle: -7.4, extension_torque: 6.09,
                extension_stiffness: 33.94}   # knee [F19], shifted to the elbow's limit, assumed
    hip:
      flexion: {peak: 145.5, max_speed: 9.18, half_speed_torque: 0.25}      # [A07] [M19]
      extension: {peak: 207.3, max_speed: 9.02, half_speed_torque: 0.164}   # [A07] [M19]
      passive: {flexion_angle: 103.7, flexion_torque: 2.44, flexion_stiffness: 5.05,
                extension_angle: -40.0, extension_torque: 1.51,
                extension_stiffness: 21.88}                      # [F19]
    knee:
      flexion: {peak: 112.0, max_speed: 16.63, half_speed_torque: 0.197}    # [A07] [M19]
      extension: {peak: 209.9, max_speed: 19.22, half_speed_torque: 0.115}  # [A07] [M19]
      passive: {flexion_angle: 137.5, flexion_torque: 11.03, flexion_stiffness: 11.33,
                extension_angle: -7.4, extension_torque: 6.09,
                extension_stiffness: 33.94}                      # [F19]
    ankle:   # flexion = dorsiflexion, extension = plantarflexion
      flexion: {peak: 42.5, max_speed: 17.27, half_speed_torque: 0.112}     # [A07] [M19]
      extension: {peak: 122.3, max_speed: 11.76, half_speed_torque: 0.411}  # [A07] [M19]
      passive: {flexion_angle: 29.8, flexion_torque: 2.03, flexion_stiffness: 38.11,
                extension_angle: -42.4, extension_torque: 0.18,
                extension_stiffness: 12.12}                      # [F19]
