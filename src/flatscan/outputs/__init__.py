"""Results out: the output catalog, its writer, metrics.json and the figures."""
