"""Private numba kernels: arrays and scalars in, arrays out. Nothing here is public API.

The kernels import nothing of qlearn outside this folder: they own the codes they
branch on (``codes``) and the shapes they take (``model``).
"""
