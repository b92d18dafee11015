# A known optimum plus seeded noise: the best verified gait of the run folder `source` on the
# same terrain (same node counts), each entry plus noise x (its uniform.yaml range width) x
# N(0, 1), clipped to the bounds. Probes the basin of attraction of that optimum:
#   python -m pipeline.run guess=perturbed guess.source=runs/table2 guess.noise=0.05
name: perturbed
kind: perturbed
source: null   # required: a run folder (runs/<name>) holding a verified gait
noise: 0.1
