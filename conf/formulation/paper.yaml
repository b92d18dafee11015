# The formulation exactly as written in Chao & Hur, eq. 3-15, Sec. V-A: how it differs from
# the default (pipeline/config.py, FormulationConfig).
name: paper
position_rows: every_node
acceleration_rows: every_node     # eq. 4, second line
acceleration_band: null
drop_boundary_duplicates: false
drop_flat_foot_redundancy: false
inactive_friction_row: equality   # eq. 14: lambda = 0 and mu*lz - lx- - lx+ = 0
impact_contacts: new              # eq. 2, 7: J_e of the newly established contact
friction_frame: world             # eq. 13: lambda_x, lambda_z
dt_bounds: [1.0e-5, 0.5]          # Sec. V-A
duration_bounds: null
min_speed: null
clearance: 0.0
clearance_profile: node
reg_acceleration: 0.0
reg_torque_rate: 0.0
scale_variables: false
# pin_origin stays true: it removes the exact x-shift invariance (not in the paper)
