# Table II: stair ascent, h = 0.08 m, w = 0.5 m (tread from w_back to w_front)
name: stair_up
stair_height: 0.08
stair_shape: envelope    # never below the real stair (eq. 17); smooth: the logistic of eq. 17
