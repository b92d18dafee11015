# IPOPT with MUMPS (ships with CasADi), exact Hessian.
name: ipopt_mumps
linear_solver: mumps
hsllib: null
tol: 1.0e-6
constr_viol_tol: 1.0e-6
max_iter: 3000
max_wall_time: 600.0
print_level: 0
mu_strategy: monotone
mu_init: 1.0e-3     # IPOPT default 0.1; 1e-3: ~30 % fewer iterations from random guesses
build: sx           # sx (one SX graph) | mx (straightforward baseline) | mapped
drop_free_rows: true
extra: {}
expect_infeasible_problem: true  # early restoration from random guesses: ~45 % fewer iterations
keep_freed_memory: true          # glibc: no mmap/page faults for MUMPS's workspace each iteration
