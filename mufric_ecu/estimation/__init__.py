"""Estimation: allocates state and parameters once and composes the kernels into one step per cycle."""
