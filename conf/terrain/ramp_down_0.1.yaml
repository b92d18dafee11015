# Table II: ramp descent, alpha = -0.1 rad
name: ramp_down_0.1
slope: -0.1
