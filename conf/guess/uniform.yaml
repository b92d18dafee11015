# Random initial guess: every decision variable uniform in a range, clipped to its bounds;
# joint angles, torso pitch and dt are uniform within their bounds (narrowed by dt below).
# The paper used MATLAB rand() without saying how it was scaled; these ranges avoid
# absurd values (10 s domains, 1000 N tangential forces) that send IPOPT into restoration.
# Keys are the variable blocks' names (pipeline/names.py).
name: uniform
kind: uniform           # uniform | bounds | smooth | perturbed (conf/guess/*.yaml)
base_x: [-0.3, 0.3]          # m, hip x at every node
base_z: [0.65, 0.8]          # m, hip height above the origin (plus the terrain there)
dq: [-1.0, 1.0]              # rad/s and m/s, every qdot component
ddq: [-5.0, 5.0]             # rad/s^2 and m/s^2
u: [-20.0, 20.0]             # N m
lam_n: [0.0, 1.0]            # x m g
lam_t: [0.0, 0.1]            # x m g, each of lambda^- (lam_tm) and lambda^+ (lam_tp)
gam: [-0.5, 0.5]             # m/s, gamma (gam_t and gam_n)
pow: [0.0, 20.0]             # W, each positive/negative power slack
imp: [0.0, 2.0]              # N s (imp_n; imp_t in [-2, 2])
dt: [0.01, 0.04]             # s per interval
step: [0.2, 0.6]             # m, the step length variable d
