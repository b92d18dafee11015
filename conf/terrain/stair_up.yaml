# Table II: stair ascent, h = 0.08 m, w = 0.5 m (tread from w_back to w_front)
name: stair_up
slope: 0.0
stair_height: 0.08
stair_w_back: -0.3
stair_w_front: 0.2
stair_shape: envelope    # never below the real stair (eq. 17); smooth: the logistic of eq. 17
stair_smoothing: 0.005
friction: 0.6
