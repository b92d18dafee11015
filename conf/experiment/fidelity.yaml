# @package _global_
# Issue 12's acceptance run of the defaults (objective fidelity): 40 seeds on flat and
# ramp_up_0.1, with domain-duration bounds, the 50 ms torque rise time, the 0.5 m/s^2
# contact-acceleration band, and the polish of every stage-1 gait at twice its intervals
# (conf/formulation/robust.yaml, conf/robot/amber3.yaml, conf/solver/ipopt_mumps.yaml).
sweep:
  name: fidelity
  seeds: 40
  terrains: [flat, ramp_up_0.1]
