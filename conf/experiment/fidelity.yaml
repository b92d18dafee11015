# @package _global_
# Issue 12's acceptance run of the candidate defaults (objective fidelity), opt-in until the
# full Table II study can be re-run with them: domain-duration bounds instead of per-interval
# dt caps, a 50 ms torque rise time, a 0.5 m/s^2 contact-acceleration band, and a polish of
# every stage-1 gait at twice its intervals -- curvature regulariser x 1e-4, 8 Gauss points
# of |power| per interval, one contact-acceleration row per contact and domain, IPOPT's
# complementarity to 1e-9, up to 1,000 iterations. One polish step: the COT alone draws
# 1-5 % of its work from the discretisation and fails verify.energy_share
# (docs/benchmarks.md). 40 seeds on flat and ramp_up_0.1.
sweep:
  name: fidelity
  seeds: 40
  terrains: [flat, ramp_up_0.1]
robot:
  torque_rise_time: 0.05
formulation:
  duration_bounds: [0.01, 0.4]
  acceleration_band: 0.5
solver:
  polish: true
  polish_regulariser: curvature
  polish_reg_factor: 1.0e-4
  polish_max_iter: 1000
  polish_nodes_factor: 2.0
  polish_compl_inf_tol: 1.0e-9
