"""Compiled backends of the planner core: the same math as the Python path, run by numba."""
