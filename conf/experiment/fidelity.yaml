# @package _global_
# Issue 12's acceptance run of the candidate defaults (objective fidelity), opt-in until the
# full Table II study can be re-run with them: domain-duration bounds instead of per-interval
# dt caps, and a polish of every stage-1 gait -- curvature regulariser x 1e-4, 8 Gauss points
# of |power| per interval, one contact-acceleration row per contact and domain -- continued
# to the COT alone (factor 0) where that still verifies. 40 seeds on flat and ramp_up_0.1.
sweep:
  name: fidelity
  seeds: 40
  terrains: [flat, ramp_up_0.1]
formulation:
  duration_bounds: [0.01, 0.4]
solver:
  polish: true
  polish_regulariser: curvature
  polish_reg_factor: 1.0e-4
  polish_continuation: [0.0]
