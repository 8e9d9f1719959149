# Myrmex robot description: the single source of the leg geometry, limits and masses.
# Source: Bachega, das Neves, Campo, Angelico, "Flexibility in Hexapod Robots: Exploring
# Mobility of the Body", IEEE Access 11 (2023), Tables 1, 4, 5 and Appendix A.
# Lengths in metres, masses in kg; angles in degrees where the key ends in _deg
# (load_model converts them to radians).
#
# Errata fixed here (see myrmex_kinematics/README.md):
#  - Table 5 gives leg 3 P_by = +96.4 mm; with theta_3 = -61.25 deg it must be -96.4 mm.
#  - Table 1 items sum to 3.519 kg, not the printed 3.604 kg; the 0.085 kg difference is
#    kept as an "unlisted" body item so the model weighs what the paper says the robot weighs.
name: myrmex
version: 1

body:
  length: 0.200            # along base_link x (the paper's y_B)
  width: 0.105
  height: 0.045            # d_4i: hip plane above the body origin (base_link origin)

# Table 5, in the paper's body frame {B}: x_B lateral (legs 1-3 at +x_B), y_B forward.
# Appendix A: gamma_3i = +90 deg for legs 1-3, -90 deg for legs 4-6; a_4i = |P_bxy|.
legs:
  - {name: leg1, theta_deg: 61.25, p_b: [0.0529, 0.0964, 0.045], gamma3_deg: 90.0}
  - {name: leg2, theta_deg: 0.0, p_b: [0.065, 0.0, 0.045], gamma3_deg: 90.0}
  - {name: leg3, theta_deg: -61.25, p_b: [0.0529, -0.0964, 0.045], gamma3_deg: 90.0}
  - {name: leg4, theta_deg: 118.75, p_b: [-0.0529, 0.0964, 0.045], gamma3_deg: -90.0}
  - {name: leg5, theta_deg: 180.0, p_b: [-0.065, 0.0, 0.045], gamma3_deg: -90.0}
  - {name: leg6, theta_deg: -118.75, p_b: [-0.0529, -0.0964, 0.045], gamma3_deg: -90.0}

# Table 4 (standard Denavit-Hartenberg, a along x_i, gamma = link twist, d along z_{i-1}).
links:
  thigh: {a: 0.0249, d: -0.060}   # a_3i, d_3i (coxa)
  femur: {a: 0.101}               # a_2i
  tibia: {a: 0.151}               # a_1i

# Collision and visual shapes of the URDF (not in the paper; sized to the aluminium parts).
# The simulator's foot contact is the foot sphere, centred on the foot tip.
shapes:
  link_radius: 0.008       # leg link cylinders
  foot_radius: 0.006       # foot sphere
  body_thickness: 0.040    # body box height

# Eighteen Hitec HSR-5990TG servos (datasheet at 7.4 V: 0.14 s/60 deg, 30 kgf cm;
# 600-2400 us gives about 180 deg of travel).
servo:
  model: Hitec HSR-5990TG
  max_speed: 7.48          # rad/s  (60 deg / 0.14 s)
  max_effort: 2.94         # N m    (30 kgf cm)
  travel_deg: 180.0

# Joint limits in the library's convention (README: zero = leg fully extended and level;
# thigh positive counter-clockwise seen from above; femur and tibia positive = foot down,
# on every leg). servo_zero_deg is the library angle at which the servo sits at its
# neutral (1500 us) position: the zero-pose offset between the DH zero and the servo zero.
# The tibia servo is mounted 60 deg bent so that its 180 deg travel covers standing poses.
joints:
  thigh: {lower_deg: -60.0, upper_deg: 60.0, servo_zero_deg: 0.0}
  femur: {lower_deg: -90.0, upper_deg: 90.0, servo_zero_deg: 0.0}
  tibia: {lower_deg: -30.0, upper_deg: 150.0, servo_zero_deg: 60.0}

# Table 1 (kg). Where each item sits in the URDF is given by "link".
masses:
  - {item: drive battery, mass: 0.312, quantity: 1, link: base}
  - {item: electronic battery, mass: 0.075, quantity: 2, link: base}
  - {item: servo (thigh joint, on the body), mass: 0.068, quantity: 6, link: base}
  - {item: servo (femur joint, on the coxa), mass: 0.068, quantity: 6, link: coxa}
  - {item: servo (tibia joint, on the femur), mass: 0.068, quantity: 6, link: femur}
  - {item: upper base, mass: 0.125, quantity: 1, link: base}
  - {item: bottom base, mass: 0.130, quantity: 1, link: base}
  - {item: thigh plate, mass: 0.024, quantity: 12, link: coxa}
  - {item: femur plate, mass: 0.032, quantity: 12, link: femur}
  - {item: tibia, mass: 0.046, quantity: 6, link: tibia}
  - {item: control board, mass: 0.160, quantity: 1, link: base}
  - {item: sensor board, mass: 0.170, quantity: 1, link: base}
  - {item: cables and others, mass: 0.300, quantity: 1, link: base}
  - {item: unlisted (printed total 3.604 minus items), mass: 0.085, quantity: 1, link: base}

# Nominal standing stance (base_link): body origin `height` above the feet plane, feet on a
# rectangle +-foot_x (longitudinal, the paper's P_y) by +-foot_y (lateral, the paper's P_x),
# middle feet at x = 0. With eqs. (29)-(30) this reproduces the paper's limiting angles:
# atan(0.100 / 0.2313) = 23.38 deg and atan(0.100 / 0.1901) = 27.75 deg.
stance:
  height: 0.100
  foot_x: 0.2313
  foot_y: 0.1901
