"""Numba kernels on plain arrays: equations of motion, integrators, step rule. Imports nothing of the face."""
