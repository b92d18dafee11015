"""Analysis of stored sweeps: Table II, COT histograms (Fig. 6) and walking tiles (Fig. 4/5)."""
