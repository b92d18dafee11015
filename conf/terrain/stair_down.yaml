# Table II: stair descent, h = -0.1 m, w = 0.5 m
name: stair_down
slope: 0.0
stair_height: -0.1
stair_w_back: -0.3
stair_w_front: 0.2
stair_shape: envelope    # never below the real stair (eq. 17); smooth: the logistic of eq. 17
stair_smoothing: 0.005
friction: 0.6
