"""Reports behind `python -m sim.bench`: work precision, ensemble bias, sensitivity, stability, membrane,
peers."""
