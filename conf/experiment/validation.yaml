# @package _global_
# The gaits the paper walked on AMBER 3 (Sec. V-D): level ground and the 5 degree
# downslope, 8 random guesses each; `make validate` replays the best of each in MuJoCo.
sweep:
  name: validation
  seeds: 8
  terrains: [flat, ramp_down_5deg]
