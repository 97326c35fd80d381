"""Compiled kernels (numba): everything compiled lives here."""
