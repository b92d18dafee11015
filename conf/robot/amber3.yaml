# AMBER 3-like planar biped with feet (Chao & Hur, Fig. 1: 1.48 m, 33.4 kg, actuated hip,
# knee and ankle, heel and toe contacts). AMBER 3's link parameters are not published, so
# segments are scaled from D. A. Winter, "Biomechanics and Motor Control of Human
# Movement", 4th ed., Wiley 2009, Table 4.1 (fractions of height H and mass M).
name: amber3
height: 1.48      # m, H (paper, Fig. 1)
mass: 33.4        # kg, M (paper, Fig. 1)
gravity: 9.81     # m/s^2
# length_frac: segment length / H (Winter Fig. 4.1 / Table 4.1)
# mass_frac: segment mass / M; com_frac: COM from the proximal joint / segment length;
# gyration_frac: radius of gyration about the COM / segment length (all Winter Table 4.1)
torso:            # head-arms-trunk (HAT), greater trochanter -> glenohumeral joint
  length_frac: 0.288    # 0.818 H (shoulder) - 0.530 H (hip)
  mass_frac: 0.678
  com_frac: 0.626       # measured up from the hip
  gyration_frac: 0.496
thigh:            # greater trochanter -> femoral condyles
  length_frac: 0.245
  mass_frac: 0.100
  com_frac: 0.433
  gyration_frac: 0.323
shank:            # femoral condyles -> medial malleolus ("leg" in Winter)
  length_frac: 0.246
  mass_frac: 0.0465
  com_frac: 0.433
  gyration_frac: 0.302
foot:             # lateral malleolus -> head of metatarsal II; length_frac is foot length
  length_frac: 0.152
  mass_frac: 0.0145
  com_frac: 0.50        # along the ankle -> toe axis
  gyration_frac: 0.475  # of the ankle -> toe distance
ankle_height_frac: 0.039  # ankle above the sole (Winter Fig. 4.1)
# Our choice (not in Winter or the paper): the heel contact sits 25% of the foot length
# behind the ankle, the toe contact 75% in front, both on the sole.
heel_frac: 0.25
legs: [A, B]      # A: stance leg of the step, B: swing leg (relabelled each step)
# Joint ranges (rad) and torque limits (N m): not published for AMBER 3; human-like ranges
# and torques large enough for a 33 kg robot (peak ~1.5 N m/kg at the hip and knee).
hip_limits: [-1.2, 0.8]     # negative = thigh forward (flexion)
knee_limits: [0.0, 2.0]     # positive = flexion; no hyperextension
ankle_limits: [-0.8, 0.8]   # positive = toe down (plantarflexion)
hip_torque: 80.0
knee_torque: 80.0
ankle_torque: 60.0
joint_velocity: 10.0        # rad/s
# s, |du/dt| <= torque limit / rise time in the last stage of a solve (null: free): a 50 ms
# rise time is a servo's bandwidth; without it the polished gait chatters (docs/benchmarks.md)
torque_rise_time: 0.05
