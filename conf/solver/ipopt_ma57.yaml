# IPOPT with HSL MA57 (needs a licensed HSL library: set solver.hsllib=/path/libhsl.so).
name: ipopt_ma57
linear_solver: ma57
hsllib: libhsl.so
tol: 1.0e-6
constr_viol_tol: 1.0e-6
max_iter: 3000
max_wall_time: 600.0
print_level: 0
mu_strategy: monotone
extra: {}
