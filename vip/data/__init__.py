"""Human-performance data: file contracts, loaders, the synthetic population and its labels."""
