# @package _global_
# A smoke run of the whole pipeline in a few minutes: 4 seeds on two terrains at reduced
# node counts.
defaults:
  - override /sweep: smoke
sweep:
  terrains: [flat, ramp_up_0.1]
nodes: [11, 11, 11, 5]
