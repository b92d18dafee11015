# Sec. V-D: the 5 degree downslope of the experiment (-0.0872665 rad)
name: ramp_down_5deg
slope: -0.0872664626
