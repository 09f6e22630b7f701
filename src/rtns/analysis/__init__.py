"""Analysis of results: convergence studies."""
