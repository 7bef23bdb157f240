"""rl/tabular."""
