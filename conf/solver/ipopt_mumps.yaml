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
# The polish (issue 12): every verified stage-1 gait again at twice the intervals, curvature
# regulariser x 1e-4, |power| at 8 Gauss points, complementarity to 1e-9 (docs/benchmarks.md)
polish: true
polish_regulariser: curvature
polish_reg_factor: 1.0e-4
polish_max_iter: 3000  # 1,000 left 30 of 140 study seeds on stage 1 (docs/benchmarks.md)
polish_nodes_factor: 2.0
polish_compl_inf_tol: 1.0e-9
