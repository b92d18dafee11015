# @package _global_
# The paper's study (Sec. V-B/C, Table II): 200 random guesses on each of seven terrains.
sweep:
  name: table2
  seeds: 200
  seed_block: 20  # seeds 0-19 of every terrain first, then 20-39, ...: a stopped study is balanced
  terrains: [flat, ramp_down_0.1, ramp_down_0.2, ramp_up_0.1, ramp_up_0.2, stair_down, stair_up]
