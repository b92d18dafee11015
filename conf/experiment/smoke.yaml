# @package _global_
# A smoke run of the whole pipeline in a few minutes: two terrains, few seeds, fewer nodes.
defaults:
  - override /sweep: smoke
nodes: [11, 11, 11, 5]
sweep:
  terrains: [flat, ramp_up_0.1]
