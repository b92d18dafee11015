"""Override lists shared by the test modules (plain data; pytest puts tests/ on sys.path)."""

SMALL = ["nodes=[7,7,7,3]", "solver.polish=false"]  # a reduced stage 1 (no polish)

# The defaults before issue 12, on which the stage-1 and polish mechanics tests are calibrated:
# per-interval dt caps, no torque-rate rows, no contact-acceleration band, no polish, and the
# polish (where a test turns it on) on the stage-1 mesh with IPOPT's own complementarity and
# one regulariser weight on every terrain. With torque-rate rows or a band in the last stage
# only, a solve's stage 1 would differ with and without the polish.
PRE_ISSUE_12 = ["solver.polish=false", "formulation.duration_bounds=null",
                "formulation.acceleration_band=null", "robot.torque_rise_time=null",
                "solver.polish_nodes_factor=1", "solver.polish_compl_inf_tol=null",
                "solver.polish_regulariser=null", "solver.polish_reg_factor=1e-3",
                "solver.polish_max_iter=500", "formulation.per_terrain.flat.polish_reg_scale=1"]
