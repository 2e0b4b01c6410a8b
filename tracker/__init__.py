"""Event vocabulary, the pure reducer over events, arches and the measures of a configuration.

No numba kernels and no MCAP live here: the tracker is plain numpy over event batches.
"""
