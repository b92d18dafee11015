# IPOPT with MUMPS (ships with CasADi), exact Hessian: the schema's default solver
# (pipeline/config.py, SolverConfig; per-stage options: method.stages[].solver).
name: ipopt_mumps
