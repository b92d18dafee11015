# @package _global_
# Sensitivity attribution (issue 14): which part of the configuration shapes the distribution
# of local optima. The same seeds under named variants, one sub-run each in
# ${paths.runs}/sensitivity/<variant>/ with its own config hash, resumable like any sweep:
#   python -m pipeline.run experiment=sensitivity        (make sensitivity)
#   python -m analysis.sensitivity --run runs/sensitivity (tables, figures, Morris indices)
# Sized for <= 2 h on 2 cores: the smoke nodes [11,11,11,5] and at most 1,000 IPOPT iterations
# per solve (the study's base, shared by every variant; docs/benchmarks.md).
# It attributes the first stage alone (method=one_stage: the polish refines each stage-1 gait;
# it does not pick one) with per-interval dt caps (which the dt variants and the Morris dt
# factor move), no torque-rate limit and no contact-acceleration band.
defaults:
  - override /method: one_stage
nodes: [11, 11, 11, 5]
solver:
  max_iter: 1000
formulation:
  duration_bounds: null
  acceleration_band: null
robot:
  torque_rise_time: null
sweep:
  name: sensitivity
  seeds: 40
  terrains: [flat, ramp_up_0.2, stair_up]
  variants:
    # --- factors, one at a time from the default: 40 seeds on flat, ramp_up_0.2, stair_up
    - {name: default, overrides: []}
    - {name: guess_bounds, overrides: ["guess=bounds"]}
    - {name: guess_smooth, overrides: ["guess=smooth"]}
    - {name: guess_perturbed, overrides: ["guess=perturbed", "guess.source=${paths.runs}/sensitivity/default", "guess.noise=0.1"]}
    - {name: reg_x0.1, overrides: ["formulation.reg_acceleration=1e-5", "formulation.reg_torque_rate=1e-6"]}
    - {name: reg_x10, overrides: ["formulation.reg_acceleration=1e-3", "formulation.reg_torque_rate=1e-4"]}
    - {name: dt_paper, overrides: ["formulation.dt_bounds=[1e-5,0.5]"]}
    - {name: durations, overrides: ["formulation.duration_bounds=[0.01,0.4]"]}
    - {name: no_speed_bound, overrides: ["formulation.min_speed=null"]}
    - {name: ipopt_no_early_restoration, overrides: ["solver.expect_infeasible_problem=false"]}
    - {name: ipopt_mu_init_0.1, overrides: ["solver.mu_init=0.1"]}
    # --- the formulation ladder: from formulation=paper to the default, one change at a time
    # (docs/formulation.md's list of departures), flat ground, 20 seeds per rung, at most 500
    # IPOPT iterations (the default converges in ~150; the paper's rungs run to the cap)
    # formulation=paper: eq. 3-15 and Sec. V-A as written
    - {name: ladder_00_paper, overrides: ["sweep.terrains=[flat]", "sweep.seeds=20", "solver.max_iter=500", "formulation=paper"]}
    # + variables scaled to O(1) (list item 14)
    - {name: ladder_01_scaling, overrides: ["sweep.terrains=[flat]", "sweep.seeds=20", "solver.max_iter=500", "formulation=paper", "formulation.scale_variables=true"]}
    # + position once per span, no acceleration rows (1)
    - {name: ladder_02_contact_rows, overrides: ["sweep.terrains=[flat]", "sweep.seeds=20", "solver.max_iter=500", "formulation=paper", "formulation.scale_variables=true", "formulation.position_rows=once_per_span", "formulation.acceleration_rows=none"]}
    # + boundary duplicates freed (2)
    - {name: ladder_03_boundary, overrides: ["sweep.terrains=[flat]", "sweep.seeds=20", "solver.max_iter=500", "formulation=paper", "formulation.scale_variables=true", "formulation.position_rows=once_per_span", "formulation.acceleration_rows=none", "formulation.drop_boundary_duplicates=true"]}
    # + flat-foot redundancy dropped (3)
    - {name: ladder_04_flat_foot, overrides: ["sweep.terrains=[flat]", "sweep.seeds=20", "solver.max_iter=500", "formulation=paper", "formulation.scale_variables=true", "formulation.position_rows=once_per_span", "formulation.acceleration_rows=none", "formulation.drop_boundary_duplicates=true", "formulation.drop_flat_foot_redundancy=true"]}
    # + inactive friction row freed (4)
    - {name: ladder_05_inactive, overrides: ["sweep.terrains=[flat]", "sweep.seeds=20", "solver.max_iter=500", "formulation=paper", "formulation.scale_variables=true", "formulation.position_rows=once_per_span", "formulation.acceleration_rows=none", "formulation.drop_boundary_duplicates=true", "formulation.drop_flat_foot_redundancy=true", "formulation.inactive_friction_row=free"]}
    # + impulses at all active contacts (5); terrain friction frame (6, the same problem on flat)
    - {name: ladder_06_impacts, overrides: ["sweep.terrains=[flat]", "sweep.seeds=20", "solver.max_iter=500", "formulation=paper", "formulation.scale_variables=true", "formulation.position_rows=once_per_span", "formulation.acceleration_rows=none", "formulation.drop_boundary_duplicates=true", "formulation.drop_flat_foot_redundancy=true", "formulation.inactive_friction_row=free", "formulation.impact_contacts=all_active", "formulation.friction_frame=terrain"]}
    # + dt in [5, 40] ms (7)
    - {name: ladder_07_dt, overrides: ["sweep.terrains=[flat]", "sweep.seeds=20", "solver.max_iter=500", "formulation=paper", "formulation.scale_variables=true", "formulation.position_rows=once_per_span", "formulation.acceleration_rows=none", "formulation.drop_boundary_duplicates=true", "formulation.drop_flat_foot_redundancy=true", "formulation.inactive_friction_row=free", "formulation.impact_contacts=all_active", "formulation.friction_frame=terrain", "formulation.dt_bounds=[0.005,0.04]"]}
    # + speed >= 0.5 m/s, 2 cm clearance (8)
    - {name: ladder_08_speed, overrides: ["sweep.terrains=[flat]", "sweep.seeds=20", "solver.max_iter=500", "formulation=paper", "formulation.scale_variables=true", "formulation.position_rows=once_per_span", "formulation.acceleration_rows=none", "formulation.drop_boundary_duplicates=true", "formulation.drop_flat_foot_redundancy=true", "formulation.inactive_friction_row=free", "formulation.impact_contacts=all_active", "formulation.friction_frame=terrain", "formulation.dt_bounds=[0.005,0.04]", "formulation.min_speed=0.5", "formulation.clearance=0.02"]}
    # + the regulariser (9)
    - {name: ladder_09_regulariser, overrides: ["sweep.terrains=[flat]", "sweep.seeds=20", "solver.max_iter=500", "formulation=paper", "formulation.scale_variables=true", "formulation.position_rows=once_per_span", "formulation.acceleration_rows=none", "formulation.drop_boundary_duplicates=true", "formulation.drop_flat_foot_redundancy=true", "formulation.inactive_friction_row=free", "formulation.impact_contacts=all_active", "formulation.friction_frame=terrain", "formulation.dt_bounds=[0.005,0.04]", "formulation.min_speed=0.5", "formulation.clearance=0.02", "formulation.reg_acceleration=1e-4", "formulation.reg_torque_rate=1e-5"]}
    # + the swing clearance along the whole swing (8, issue 13): the default formulation on flat
    # ground (named paper; formulation.per_terrain acts on stairs only; not in the measured results)
    - {name: ladder_10_swing_clearance, overrides: ["sweep.terrains=[flat]", "sweep.seeds=20", "solver.max_iter=500", "formulation=paper", "formulation.scale_variables=true", "formulation.position_rows=once_per_span", "formulation.acceleration_rows=none", "formulation.drop_boundary_duplicates=true", "formulation.drop_flat_foot_redundancy=true", "formulation.inactive_friction_row=free", "formulation.impact_contacts=all_active", "formulation.friction_frame=terrain", "formulation.dt_bounds=[0.005,0.04]", "formulation.min_speed=0.5", "formulation.clearance=0.02", "formulation.reg_acceleration=1e-4", "formulation.reg_torque_rate=1e-5", "formulation.clearance_profile=sine", "formulation.clearance=0.01"]}
    # --- Morris screening of the continuous knobs (pipeline/screening.py; generated by
    # python -m pipeline.screening, checked by tests/test_sensitivity.py): flat, 8 seeds
    - {name: morris_0_0, overrides: ["sweep.terrains=[flat]", "sweep.seeds=8", "formulation.reg_acceleration=0.000316228", "formulation.reg_torque_rate=3.16228e-05", "formulation.min_speed=0.633333", "formulation.dt_bounds=[0.005,0.04]", "solver.mu_init=0.01"]}
    - {name: morris_0_1, overrides: ["sweep.terrains=[flat]", "sweep.seeds=8", "formulation.reg_acceleration=1.4678e-05", "formulation.reg_torque_rate=1.4678e-06", "formulation.min_speed=0.633333", "formulation.dt_bounds=[0.005,0.04]", "solver.mu_init=0.01"]}
    - {name: morris_0_2, overrides: ["sweep.terrains=[flat]", "sweep.seeds=8", "formulation.reg_acceleration=1.4678e-05", "formulation.reg_torque_rate=1.4678e-06", "formulation.min_speed=0.633333", "formulation.dt_bounds=[0.005,0.04]", "solver.mu_init=0.0001"]}
    - {name: morris_0_3, overrides: ["sweep.terrains=[flat]", "sweep.seeds=8", "formulation.reg_acceleration=1.4678e-05", "formulation.reg_torque_rate=1.4678e-06", "formulation.min_speed=0.633333", "formulation.dt_bounds=[0.005,0.08]", "solver.mu_init=0.0001"]}
    - {name: morris_0_4, overrides: ["sweep.terrains=[flat]", "sweep.seeds=8", "formulation.reg_acceleration=1.4678e-05", "formulation.reg_torque_rate=1.4678e-06", "formulation.min_speed=0.3", "formulation.dt_bounds=[0.005,0.08]", "solver.mu_init=0.0001"]}
    - {name: morris_1_0, overrides: ["sweep.terrains=[flat]", "sweep.seeds=8", "formulation.reg_acceleration=1.4678e-05", "formulation.reg_torque_rate=1.4678e-06", "formulation.min_speed=0.8", "formulation.dt_bounds=[0.005,0.04]", "solver.mu_init=0.0001"]}
    - {name: morris_1_1, overrides: ["sweep.terrains=[flat]", "sweep.seeds=8", "formulation.reg_acceleration=1.4678e-05", "formulation.reg_torque_rate=1.4678e-06", "formulation.min_speed=0.8", "formulation.dt_bounds=[0.005,0.04]", "solver.mu_init=0.01"]}
    - {name: morris_1_2, overrides: ["sweep.terrains=[flat]", "sweep.seeds=8", "formulation.reg_acceleration=1.4678e-05", "formulation.reg_torque_rate=1.4678e-06", "formulation.min_speed=0.8", "formulation.dt_bounds=[0.005,0.08]", "solver.mu_init=0.01"]}
    - {name: morris_1_3, overrides: ["sweep.terrains=[flat]", "sweep.seeds=8", "formulation.reg_acceleration=1.4678e-05", "formulation.reg_torque_rate=1.4678e-06", "formulation.min_speed=0.466667", "formulation.dt_bounds=[0.005,0.08]", "solver.mu_init=0.01"]}
    - {name: morris_1_4, overrides: ["sweep.terrains=[flat]", "sweep.seeds=8", "formulation.reg_acceleration=0.000316228", "formulation.reg_torque_rate=3.16228e-05", "formulation.min_speed=0.466667", "formulation.dt_bounds=[0.005,0.08]", "solver.mu_init=0.01"]}
    - {name: morris_2_0, overrides: ["sweep.terrains=[flat]", "sweep.seeds=8", "formulation.reg_acceleration=1.4678e-05", "formulation.reg_torque_rate=1.4678e-06", "formulation.min_speed=0.3", "formulation.dt_bounds=[0.005,0.06]", "solver.mu_init=0.001"]}
    - {name: morris_2_1, overrides: ["sweep.terrains=[flat]", "sweep.seeds=8", "formulation.reg_acceleration=1.4678e-05", "formulation.reg_torque_rate=1.4678e-06", "formulation.min_speed=0.3", "formulation.dt_bounds=[0.005,0.02]", "solver.mu_init=0.001"]}
    - {name: morris_2_2, overrides: ["sweep.terrains=[flat]", "sweep.seeds=8", "formulation.reg_acceleration=0.000316228", "formulation.reg_torque_rate=3.16228e-05", "formulation.min_speed=0.3", "formulation.dt_bounds=[0.005,0.02]", "solver.mu_init=0.001"]}
    - {name: morris_2_3, overrides: ["sweep.terrains=[flat]", "sweep.seeds=8", "formulation.reg_acceleration=0.000316228", "formulation.reg_torque_rate=3.16228e-05", "formulation.min_speed=0.633333", "formulation.dt_bounds=[0.005,0.02]", "solver.mu_init=0.001"]}
    - {name: morris_2_4, overrides: ["sweep.terrains=[flat]", "sweep.seeds=8", "formulation.reg_acceleration=0.000316228", "formulation.reg_torque_rate=3.16228e-05", "formulation.min_speed=0.633333", "formulation.dt_bounds=[0.005,0.02]", "solver.mu_init=0.1"]}
    - {name: morris_3_0, overrides: ["sweep.terrains=[flat]", "sweep.seeds=8", "formulation.reg_acceleration=3.16228e-06", "formulation.reg_torque_rate=3.16228e-07", "formulation.min_speed=0.8", "formulation.dt_bounds=[0.005,0.04]", "solver.mu_init=0.1"]}
    - {name: morris_3_1, overrides: ["sweep.terrains=[flat]", "sweep.seeds=8", "formulation.reg_acceleration=6.81292e-05", "formulation.reg_torque_rate=6.81292e-06", "formulation.min_speed=0.8", "formulation.dt_bounds=[0.005,0.04]", "solver.mu_init=0.1"]}
    - {name: morris_3_2, overrides: ["sweep.terrains=[flat]", "sweep.seeds=8", "formulation.reg_acceleration=6.81292e-05", "formulation.reg_torque_rate=6.81292e-06", "formulation.min_speed=0.466667", "formulation.dt_bounds=[0.005,0.04]", "solver.mu_init=0.1"]}
    - {name: morris_3_3, overrides: ["sweep.terrains=[flat]", "sweep.seeds=8", "formulation.reg_acceleration=6.81292e-05", "formulation.reg_torque_rate=6.81292e-06", "formulation.min_speed=0.466667", "formulation.dt_bounds=[0.005,0.04]", "solver.mu_init=0.001"]}
    - {name: morris_3_4, overrides: ["sweep.terrains=[flat]", "sweep.seeds=8", "formulation.reg_acceleration=6.81292e-05", "formulation.reg_torque_rate=6.81292e-06", "formulation.min_speed=0.466667", "formulation.dt_bounds=[0.005,0.08]", "solver.mu_init=0.001"]}
    - {name: morris_4_0, overrides: ["sweep.terrains=[flat]", "sweep.seeds=8", "formulation.reg_acceleration=3.16228e-06", "formulation.reg_torque_rate=3.16228e-07", "formulation.min_speed=0.8", "formulation.dt_bounds=[0.005,0.06]", "solver.mu_init=0.01"]}
    - {name: morris_4_1, overrides: ["sweep.terrains=[flat]", "sweep.seeds=8", "formulation.reg_acceleration=3.16228e-06", "formulation.reg_torque_rate=3.16228e-07", "formulation.min_speed=0.8", "formulation.dt_bounds=[0.005,0.06]", "solver.mu_init=0.0001"]}
    - {name: morris_4_2, overrides: ["sweep.terrains=[flat]", "sweep.seeds=8", "formulation.reg_acceleration=3.16228e-06", "formulation.reg_torque_rate=3.16228e-07", "formulation.min_speed=0.466667", "formulation.dt_bounds=[0.005,0.06]", "solver.mu_init=0.0001"]}
    - {name: morris_4_3, overrides: ["sweep.terrains=[flat]", "sweep.seeds=8", "formulation.reg_acceleration=3.16228e-06", "formulation.reg_torque_rate=3.16228e-07", "formulation.min_speed=0.466667", "formulation.dt_bounds=[0.005,0.02]", "solver.mu_init=0.0001"]}
    - {name: morris_4_4, overrides: ["sweep.terrains=[flat]", "sweep.seeds=8", "formulation.reg_acceleration=6.81292e-05", "formulation.reg_torque_rate=6.81292e-06", "formulation.min_speed=0.466667", "formulation.dt_bounds=[0.005,0.02]", "solver.mu_init=0.0001"]}
