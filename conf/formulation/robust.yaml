# Our default: the paper's generalized contact constraints (same variables and rows in
# every domain, only bounds change), with the changes measured in docs/benchmarks.md.
name: robust
position_rows: once_per_span   # Phi = 0 only at the guard that starts a contact span
velocity_rows: every_node      # gamma = J qdot = 0 at every active node (eq. 13)
acceleration_rows: none        # eq. 4's J qddot + Jdot qdot = 0 dropped: implied up to discretization
drop_boundary_duplicates: true # rows a domain's first node repeats from the last node
drop_flat_foot_redundancy: true  # heel+toe of one foot: toe tangential rows/forces dropped
inactive_friction_row: free    # lambda = 0 by bounds; the row mu*lz - lx- - lx+ = 0 dropped
impact_contacts: all_active    # impulse at every contact active after the impact
friction_frame: terrain        # friction cone normal to the ramp
dt_bounds: [0.005, 0.04]       # s per interval: unused while duration_bounds are set
duration_bounds: [0.01, 0.4]   # s per domain, T_n = (M_n - 1)/2 dt_n: nodes are discretization only
acceleration_band: 0.5         # m/s^2, |J qddot + Jdot qdot| at contacts without a row (last stage)
torso_pitch: 0.15              # rad on flat ground; ramps use |alpha| (Sec. V-A)
d_min: 0.2                     # m, eq. 8
min_speed: 0.5                 # m/s average over the step
step_time: [0.0, .inf]         # s
clearance_profile: sine        # Phi >= clearance sin(pi s) for the swing heel and toe (issue 13)
clearance: 0.01                # m, the profile's top (node: at one node, clearance_domain/_at)
clearance_domain: heel_off
clearance_at: 0.5
reg_acceleration: 1.0e-4       # x int ||qddot||^2 dt
reg_torque_rate: 1.0e-5        # x sum ||u_{k+1} - u_k||^2 / h
scale_variables: true          # NLP variables O(1)
pin_origin: true
# Stair descent keeps the one-node clearance: 1 cm along the swing, its best gait fell after 9
# of 10 steps in MuJoCo; 2 cm along the swing, 2 of 6 seeds infeasible (docs/validation.md).
# Flat ground's polish regulariser at half the weights (x 5e-5 instead of 1e-4): its COT is
# ~9x smaller than a ramp's, so the same weights are ~9x its share (docs/benchmarks.md).
# Stairs bound each domain as the per-interval caps [5, 40] ms did at the default nodes
# (heel strike >= 50 ms, toe strike <= 80 ms), now in seconds: with [0.01, 0.4] s stage 1
# shortened heel strike to 10 ms and the foot entered the stair corner (docs/benchmarks.md).
per_terrain:
  stair_down:
    clearance_profile: node
    clearance: 0.02
    domain_duration_bounds: &stair_durations
      {flat_foot: [0.05, 0.4], heel_off: [0.05, 0.4], heel_strike: [0.05, 0.4], toe_strike: [0.01, 0.08]}
  stair_up: {domain_duration_bounds: *stair_durations}
  flat: {polish_reg_scale: 0.5}
