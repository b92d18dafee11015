# Tolerances of the independent verification (pipeline/verify/, numpy).
defect: 1.0e-5
dynamics: 1.0e-4
contact_position: 2.0e-3
contact_velocity: 2.0e-2     # m/s, at nodes and on the interpolants between them
contact_acceleration: 1.0     # m/s^2: the robust formulation imposes contact velocity at every
                              # node; acceleration then vanishes only up to discretization
                              # (0.18 m/s^2 at [21,21,21,5], 0.30 at [11,11,11,5])
force: 1.0e-5
impact: 1.0e-4
periodic: 1.0e-5
clearance: 1.0e-4
energy: 1.0e-2
energy_share: 1.0e-2          # the energy residual per |work| of the step: a COT is only as
                              # accurate as its gait's energy balance (0.01 % for stage 1)
cot_agreement: 0.3
interpolation_points: 16
active_tol: 1.0e-4            # active-bound report (pipeline.active): |v - b| <= tol max(1, |b|).
                              # IPOPT (tol 1e-6, monotone mu) ends at mu ~ 1.5e-7: an active bound
                              # sits mu/z from it, measured 1e-8..3e-5 (multipliers 1e-2..1e-4),
                              # the nearest inactive ones >= 2e-4 (flat, ramp; 11 and 21 nodes)
penetration: 0.002            # m, heel/toe/sole into the exact terrain (eq. 17) between nodes
                              # (res_terrain_penetration); inf: measured, not gating
penetration_points: 10        # samples per Hermite-Simpson interval
