# Tolerances of the independent verification (pipeline/verify.py, numpy).
defect: 1.0e-5
dynamics: 1.0e-4
contact_position: 2.0e-3
contact_velocity: 2.0e-2
contact_acceleration: 1.0e-4
force: 1.0e-5
impact: 1.0e-4
periodic: 1.0e-5
clearance: 1.0e-4
energy: 1.0e-2
cot_agreement: 0.3
interpolation_points: 16
