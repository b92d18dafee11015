# Table II: ramp descent, alpha = -0.2 rad
name: ramp_down_0.2
slope: -0.2
