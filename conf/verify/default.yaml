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
active_tol: 1.0e-5            # active-bound report (pipeline.active): |multiplier| max(1, |b|) >
                              # tol (IPOPT's lam_x per scaled variable, lam_g per unit of the row).
                              # Polished gaits (flat, ramps; [7,7,7,3] -> [13,13,13,5]): active
                              # >= 1.3e-5, inactive <= 6.0e-6. Stage 1 (mu ~ 4e-8) has inactive Phi
                              # rows up to 3e-4: its report also names near-ground swing contacts
penetration: 0.002            # m, heel/toe/sole into the exact terrain (eq. 17) between nodes
                              # (res_terrain_penetration); inf: measured, not gating
penetration_points: 10        # samples per Hermite-Simpson interval
