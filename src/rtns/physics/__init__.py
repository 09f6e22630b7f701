"""Physics: one module per force or law (tension laws, thrust), as small numba kernels."""
