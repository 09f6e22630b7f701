"""Figures and animation of a Result."""
