# The formulation exactly as written in Chao & Hur, eq. 3-15, Sec. V-A.
name: paper
position_rows: every_node
velocity_rows: every_node
acceleration_rows: every_node     # eq. 4, second line
drop_boundary_duplicates: false
drop_flat_foot_redundancy: false
inactive_friction_row: equality   # eq. 14: lambda = 0 and mu*lz - lx- - lx+ = 0
impact_contacts: new              # eq. 2, 7: J_e of the newly established contact
friction_frame: world             # eq. 13: lambda_x, lambda_z
dt_bounds: [1.0e-5, 0.5]          # Sec. V-A
torso_pitch: 0.15
d_min: 0.2
min_speed: null
step_time: [0.0, .inf]
clearance: 0.0
clearance_domain: heel_off
clearance_at: 0.5
reg_acceleration: 0.0
reg_torque_rate: 0.0
scale_variables: false          # NLP variables O(1)
pin_origin: true                  # removes the exact x-shift invariance (not in the paper)
