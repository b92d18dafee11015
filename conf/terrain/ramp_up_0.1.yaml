# Table II: ramp ascent, alpha = 0.1 rad
name: ramp_up_0.1
slope: 0.1
