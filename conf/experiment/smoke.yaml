# @package _global_
# A smoke run of the whole pipeline in a few minutes: sweep=smoke on two terrains.
defaults:
  - override /sweep: smoke
sweep:
  terrains: [flat, ramp_up_0.1]
