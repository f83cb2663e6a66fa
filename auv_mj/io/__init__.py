"""Input/output: output folders, trajectory/metrics files and Rerun recordings."""
