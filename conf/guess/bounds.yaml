# The paper's rand() (Sec. V-C): every decision variable uniform within its own bounds
# (joint angles, torques within the torque limits, Delta t within formulation.dt_bounds,
# forces >= 0, ...). Where a bound is infinite (qdot, qddot, forces' upper side, the base
# position, gamma, power slacks), the uniform range of conf/guess/uniform.yaml supplies that
# side: the finite surrogate.
name: bounds
kind: bounds
