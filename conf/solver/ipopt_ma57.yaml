# IPOPT with HSL MA57 (needs a licensed HSL library: set solver.hsllib=/path/libhsl.so).
# Only the linear solver changes; every other key is the default (pipeline/config.py).
name: ipopt_ma57
linear_solver: ma57
hsllib: libhsl.so
