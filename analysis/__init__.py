"""Analysis of stored sweeps: Table II, distinct optima, COT histograms (Fig. 6), walking tiles
(Fig. 4/5), phase portraits with forces and torques (Fig. 9), and the report that links them."""
