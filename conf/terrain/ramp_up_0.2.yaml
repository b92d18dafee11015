# Table II: ramp ascent, alpha = 0.2 rad
name: ramp_up_0.2
slope: 0.2
