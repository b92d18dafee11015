# Table II: stair descent, h = -0.1 m, w = 0.5 m
name: stair_down
stair_height: -0.1
stair_shape: envelope    # never below the real stair (eq. 17); smooth: the logistic of eq. 17
