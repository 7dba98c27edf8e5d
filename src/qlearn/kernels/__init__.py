"""Private numba kernels: arrays and scalars in, arrays out. Nothing here is public API."""
