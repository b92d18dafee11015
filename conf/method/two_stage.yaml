# The default method (pipeline/config.py, MethodConfig; docs/formulation.md): its stages,
# in order, as they read in the schema --
#   - {name: explore, start: guess}
#   - {name: polish, start: previous, nodes_factor: 2.0, reg_factor: 1.0e-4,
#      rows: [torque_rate, acceleration_band],
#      formulation: {regulariser: curvature, cot_quadrature_points: 8,
#                    acceleration_rows: once_per_domain},
#      solver: {mu_init: 1.0e-6, max_iter: 3000, compl_inf_tol: 1.0e-9,
#               expect_infeasible_problem: false},
#      per_terrain: {flat: {reg_scale: 0.5}}}
# Print the composed list with: python -m pipeline.solve --cfg job --package method
name: two_stage
